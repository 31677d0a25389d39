"""The landing page at / for browsers, and its JSON twin for scripts."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings


def test_browsers_get_the_landing_page_and_scripts_get_json(tmp_path) -> None:
    app = create_app(Settings.from_env({}, db=tmp_path / "t.db", viewer=False, workers=1))
    with TestClient(app) as client:
        page = client.get("/", headers={"accept": "text/html"})
        assert page.status_code == 200 and "text/html" in page.headers["content-type"]
        assert "/docs" in page.text and "{api}" not in page.text
        doc = client.get("/").json()
        assert doc["docs"] == "/docs" and doc["api"] == "/api"
