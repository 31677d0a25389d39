"""A closed cluster: a LocalCluster that speaks TLS only, a service job on it, and a sweep.

The certificates come from the documented command (docker/dask-certs.sh).
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Iterator

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from service_support import REPO, create_board, make_settings, submit, tiny_doc, wait_job
from tiltcore import cli, formats
from tiltcore.runs.cluster import ClusterError, connect, tls_security
from tiltcore.sim import verify

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("certs")
    subprocess.run(["bash", str(REPO / "docker" / "dask-certs.sh"), str(d)], check=True, capture_output=True)
    return d


@pytest.fixture(scope="module")
def cluster(certs: Path) -> Iterator[str]:
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=":0", memory_limit=0, protocol="tls://",
                                  security=tls_security(certs)) as c:
        yield c.scheduler_address


def test_the_scheduler_speaks_tls_only(cluster):
    assert cluster.startswith("tls://127.0.0.1:")
    with pytest.raises(ClusterError):
        connect(cluster.replace("tls://", "tcp://"), timeout=3)  # a client without the certificates gets nowhere


def test_a_folder_short_of_certificates_names_the_missing_files(tmp_path):
    (tmp_path / "ca.pem").write_text("")
    with pytest.raises(ClusterError, match="no node.pem, node.key in this folder"):
        tls_security(tmp_path)


def test_a_service_job_runs_on_the_tls_cluster(tmp_path, certs, cluster):
    settings = make_settings(tmp_path / "tilt.db", dask_scheduler=cluster, dask_security=certs)
    with TestClient(create_app(settings)) as c:
        bid = create_board(c, tiny_doc())
        job = wait_job(c, submit(c, bid, planner="ggd", timeout_s=20)["id"], timeout=90)
        assert job["status"] == "solved", job
        moves = c.get(f"/api/jobs/{job['id']}/solution").json()["moves"]
        assert verify(formats.from_data(tiny_doc()), moves)


def test_a_sweep_runs_on_the_tls_cluster(tmp_path, certs, cluster):
    inst = tmp_path / "tiny.json"
    inst.write_text(formats.dumps(formats.from_data(tiny_doc())))
    out = tmp_path / "r.jsonl"
    assert cli.main(["bench", str(inst), "--planner", "ggd", "--timeout", "10", "--dask", cluster,
                     "--dask-security", str(certs), "-q", "--out", str(out)]) == 0
    assert '"status":"solved"' in out.read_text()
