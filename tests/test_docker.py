"""docker/: the compose file parses, and every command, module, file and port it names exists.

No Docker engine is needed: the compose file is read with the small reader
below (the block-style subset it is written in), checked against PyYAML
when that is importable, and its commands are run with ``--help`` here.
"""

from __future__ import annotations

import importlib
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from app.main import create_app
from app.settings import Settings
from tiltcore import cli

REPO = Path(__file__).resolve().parents[1]
DOCKER = REPO / "docker"
COMPOSE = DOCKER / "compose.yaml"
DOCKERFILE = DOCKER / "Dockerfile"
BIN = Path(sys.executable).parent


# -- a reader for the YAML subset the compose file uses --------------------------------------


def _scalar(text: str) -> Any:
    """A plain or double-quoted scalar, or a flow sequence/mapping written as JSON."""
    text = text.strip()
    if text[:1] in ('"', "[", "{"):
        return json.loads(text)
    if re.fullmatch(r"-?\d+", text):
        return int(text)
    return {"true": True, "false": False, "null": None, "~": None}.get(text, text)


def _strip_comment(line: str) -> str:
    out, quoted = [], False
    for i, ch in enumerate(line):
        if ch == '"':
            quoted = not quoted
        if ch == "#" and not quoted and (i == 0 or line[i - 1].isspace()):
            break
        out.append(ch)
    return "".join(out).rstrip()


def read_yaml(text: str) -> Any:
    """Block mappings and sequences by indentation, scalars as in :func:`_scalar`."""
    lines = [(len(ln) - len(ln.lstrip(" ")), ln.strip()) for ln in map(_strip_comment, text.splitlines()) if ln.strip()]
    pos = 0

    def block(indent: int) -> Any:
        nonlocal pos
        if lines[pos][1].startswith("- "):
            seq = []
            while pos < len(lines) and lines[pos][0] == indent and lines[pos][1].startswith("- "):
                seq.append(_scalar(lines[pos][1][2:]))
                pos += 1
            return seq
        mapping: dict[str, Any] = {}
        while pos < len(lines) and lines[pos][0] == indent:
            key, sep, rest = lines[pos][1].partition(":")
            assert sep, f"expected 'key: value', got {lines[pos][1]!r}"
            pos += 1
            if rest.strip():
                mapping[key.strip()] = _scalar(rest)
            elif pos < len(lines) and lines[pos][0] > indent:
                mapping[key.strip()] = block(lines[pos][0])
            elif pos < len(lines) and lines[pos][0] == indent and lines[pos][1].startswith("- "):
                mapping[key.strip()] = block(indent)  # a sequence at the key's own indentation
            else:
                mapping[key.strip()] = None
        return mapping

    doc = block(0)
    assert pos == len(lines), f"unread line: {lines[pos][1]!r}"
    return doc


@pytest.fixture(scope="module")
def compose() -> dict:
    return read_yaml(COMPOSE.read_text())


def dockerfile_instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) of the Dockerfile, continuation lines joined."""
    text = re.sub(r"\\\n", " ", DOCKERFILE.read_text())
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


# -- the compose file -------------------------------------------------------------------------


def test_the_reader_agrees_with_pyyaml_when_it_is_there(compose):
    yaml = pytest.importorskip("yaml")
    assert yaml.safe_load(COMPOSE.read_text()) == compose


def test_service_scheduler_two_workers_and_a_database_volume(compose):
    services = compose["services"]
    assert set(services) == {"api", "scheduler", "worker"}
    assert services["worker"]["deploy"]["replicas"] == 2
    api = services["api"]
    db = Path(api["environment"]["TILT_DB"])
    mounts = dict(v.split(":", 1) for v in api["volumes"])
    assert mounts.get(next(iter(compose["volumes"]))) == str(db.parent), "the database must live on the named volume"
    assert api["command"] == ["tilt", "serve"]


def test_the_service_and_the_workers_find_the_scheduler(compose):
    services = compose["services"]
    sched = services["scheduler"]["command"]
    port = sched[sched.index("--port") + 1]
    address = f"tcp://scheduler:{port}"
    assert services["api"]["environment"]["TILT_DASK_SCHEDULER"] == address
    assert services["worker"]["command"][2] == address
    assert set(services["worker"]["depends_on"]) == {"scheduler"}


def test_the_cluster_is_closed_and_only_the_api_port_is_published(compose):
    services = compose["services"]
    env = services["api"]["environment"]
    s = Settings.from_env(env)
    assert s.host == "0.0.0.0"
    assert services["api"]["ports"] == [f"{s.port}:{s.port}"]
    for name in ("scheduler", "worker"):
        assert "ports" not in services[name] and services[name]["networks"] == ["cluster"], name
    assert compose["networks"]["cluster"]["internal"] is True
    assert set(services["api"]["networks"]) == {"cluster", "public"}


def test_the_service_listening_beyond_loopback_asks_for_tokens(compose):
    api = compose["services"]["api"]
    secret = api["environment"]["TILT_API_TOKENS"]
    assert secret == f"/run/secrets/{api['secrets'][0]}"
    source = COMPOSE.parent / compose["secrets"][api["secrets"][0]]["file"]
    assert source.parent == DOCKER and "docker/tokens.txt" in (REPO / ".gitignore").read_text().split()


def test_every_build_names_an_existing_context_and_dockerfile(compose):
    for name, svc in compose["services"].items():
        context = (COMPOSE.parent / svc["build"]["context"]).resolve()
        assert context == REPO, name
        assert (context / svc["build"]["dockerfile"]).resolve() == DOCKERFILE
        assert svc["image"] == "tilt:latest"


def _options(command: list[str]) -> list[str]:
    return [w.split("=", 1)[0] for w in command if w.startswith("--")]


@pytest.mark.parametrize("service", ["scheduler", "worker", "api"])
def test_each_command_exists_and_takes_its_options(compose, service):
    command = compose["services"][service]["command"]
    exe = BIN / command[0]
    assert exe.exists(), f"{command[0]} is not installed with the package"
    sub = command[1]
    out = subprocess.run([str(exe), sub, "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for opt in _options(command):
        assert opt in out.stdout, f"{service}: {shlex.join(command[:2])} has no option {opt}"


def test_the_worker_preload_module_has_its_setup_hook(compose):
    command = compose["services"]["worker"]["command"]
    module = importlib.import_module(command[command.index("--preload") + 1])
    assert callable(module.dask_setup)


def test_the_api_command_parses_and_the_health_check_asks_a_real_route(compose):
    api = compose["services"]["api"]
    args = cli.build_parser().parse_args(api["command"][1:])
    assert args.command == "serve"
    probe = api["healthcheck"]["test"]
    assert probe[:2] == ["CMD", "python"]
    url = re.search(r"http://127\.0\.0\.1:(\d+)(/[^'\"]*)", probe[-1])
    assert url and int(url.group(1)) == int(api["environment"]["TILT_PORT"])
    assert url.group(2) in create_app(Settings.from_env({}, viewer=False)).openapi()["paths"]


# -- the Dockerfile --------------------------------------------------------------------------------


def test_the_image_is_slim_python_that_the_package_accepts():
    base = [a for k, a in dockerfile_instructions() if k == "FROM"]
    assert len(base) == 1
    m = re.fullmatch(r"python:3\.(\d+)-slim", base[0])
    assert m and int(m.group(1)) >= 11  # pyproject: requires-python >= 3.11


def test_everything_copied_into_the_image_exists():
    copies = [a.split() for k, a in dockerfile_instructions() if k == "COPY"]
    assert copies
    for words in copies:
        for src in words[:-1]:
            assert (REPO / src).exists(), src
    ignore = (DOCKER / "Dockerfile.dockerignore").read_text().splitlines()
    for words in copies:
        for src in words[:-1]:
            assert f"!{src.rstrip('/')}" in {ln.rstrip('/') for ln in ignore}, f"{src} is kept out of the build context"


def test_a_non_root_user_warms_the_numba_cache_during_the_build():
    steps = dockerfile_instructions()
    users = [i for i, (k, _) in enumerate(steps) if k == "USER"]
    assert users and steps[users[-1]][1] not in ("root", "0")
    warm = [i for i, (k, a) in enumerate(steps) if k == "RUN" and "python -m tiltcore.warm" in a]
    assert warm and warm[0] > users[-1], "the cache must be warmed as the user who runs the kernels"
    env = " ".join(a for k, a in steps if k == "ENV")
    assert "NUMBA_CACHE_DIR=" in env
    cmd = json.loads(next(a for k, a in steps if k == "CMD"))
    assert cmd == ["tilt", "serve"]


def test_the_warm_up_the_build_runs_succeeds():
    out = subprocess.run([sys.executable, "-m", "tiltcore.warm"], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "kernels ready" in out.stdout
