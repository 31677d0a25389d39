"""Settings from TILT_* environment variables."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.settings import Settings, SettingsError, cores


def test_defaults():
    s = Settings.from_env({})
    assert s.db == Path("data/tilt.db") and s.host == "127.0.0.1" and s.port == 8000
    assert s.viewer_port == 8080 and s.viewer is True and s.dask_scheduler is None
    assert s.workers == max(1, cores() - 1) >= 1
    assert s.job_max_mb >= 256


def test_values_come_from_the_environment():
    s = Settings.from_env({
        "TILT_DB": "/tmp/x.db", "TILT_HOST": "0.0.0.0", "TILT_PORT": "9000", "TILT_VIEWER_PORT": "9001",
        "TILT_WORKERS": "3", "TILT_DASK_SCHEDULER": "tcp://h:8786", "TILT_VIEWER": "0", "TILT_MAX_QUEUE": "7",
        "TILT_JOB_MAX_MB": "512", "TILT_PLANNER_MODULES": "a.b, c",
    })
    assert (s.db, s.host, s.port, s.viewer_port, s.workers) == (Path("/tmp/x.db"), "0.0.0.0", 9000, 9001, 3)
    assert s.dask_scheduler == "tcp://h:8786" and s.viewer is False and s.max_queue == 7
    assert s.job_max_mb == 512 and s.planner_modules == ("a.b", "c")
    assert s.client_host == "127.0.0.1" and s.api_url == "http://127.0.0.1:9000"


@pytest.mark.parametrize("name, value, words", [
    ("TILT_PORT", "eighty", "TILT_PORT: expected an integer"),
    ("TILT_PORT", "70000", "above"),
    ("TILT_WORKERS", "0", "below"),
    ("TILT_VIEWER", "maybe", "1 or 0"),
    ("TILT_MAX_TIMEOUT", "x", "a number"),
])
def test_a_bad_value_names_the_variable(name, value, words):
    with pytest.raises(SettingsError, match=words):
        Settings.from_env({name: value})


def test_serve_reports_a_bad_setting_and_exits_2(monkeypatch, capsys):
    from app.main import serve

    monkeypatch.setenv("TILT_PORT", "nope")
    assert serve() == 2
    assert "TILT_PORT" in capsys.readouterr().err
