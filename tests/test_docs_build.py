"""The docs site builds: ``mkdocs build --strict`` (a warning fails it), and the API reference
holds the objects its pages name, with the docstrings' Sphinx roles turned into links and the
constants' ``#:`` comments as their docstrings."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api"
NEEDED = ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python")


def _missing(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is None
    except ModuleNotFoundError:  # the parent package of a dotted name
        return True


MISSING = [name for name in NEEDED if _missing(name)]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        bool(MISSING),
        reason=f"the docs extra is not installed (no {', '.join(MISSING)}): pip install '.[docs]'",
    ),
]

#: Objects a user of the Python API looks up, and the page that must hold each.
EXPECTED = {
    "calibration": (
        "robcal.calibration.calibrate",
        "robcal.calibration.CalibrationResult",
        "robcal.campaign.calibrate_campaign",
    ),
    "robot": (
        "robcal.robot.Robot",
        "robcal.kinematics.forward",
        "robcal.parameters.Parameter",
        "robcal.parameters.DEFAULT_TOLERANCES",
    ),
    "io": ("robcal.io.robot_file.load_robot", "robcal.io.dataset.read_dataset"),
    # LABELS and DEFAULT_TOLERANCES are documented by ``#:`` comments (tools/griffe_roles.py)
    "estimators": (
        "robcal.estimators.lm.levenberg_marquardt",
        "robcal.estimators.base.Estimate",
        "robcal.estimators.LABELS",
    ),
    "problems": ("robcal.problems.protocols.CalibrationProblem",),
    "analysis": ("robcal.identifiability.analyze",),
    "simulation": ("robcal.study.run_seed_study",),
    "errors": ("robcal.errors.RobcalError",),
}


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("docs") / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "PYTHONPATH": str(ROOT / "src")}
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    return out, run.stdout + run.stderr


def _ids(page: Path) -> set[str]:
    return set(re.findall(r'id="([^"]+)"', page.read_text(encoding="utf-8")))


def test_build_is_strict_and_clean(site: tuple[Path, str]) -> None:
    out, log = site
    assert "WARNING" not in log, log
    assert (out / "index.html").is_file()
    assert (out / "changelog" / "index.html").is_file()


def test_every_api_directive_renders_its_module(site: tuple[Path, str]) -> None:
    out, _ = site
    pages = sorted(API.glob("*.md"))
    assert len(pages) > 5
    nav = (out / "api" / "index.html").read_text(encoding="utf-8")
    for md in pages:
        html = out / "api" / ("" if md.stem == "index" else md.stem) / "index.html"
        assert html.is_file(), md
        if md.stem != "index":
            assert f'href="{md.stem}/"' in nav, f"{md.name} is not in the site's nav"
        modules = re.findall(r"^::: (\S+)", md.read_text(encoding="utf-8"), flags=re.MULTILINE)
        assert modules or md.stem == "index", md
        ids = _ids(html)
        for module in modules:
            assert module in ids, f"{md.name}: ::: {module} rendered nothing"


def test_expected_objects_and_links(site: tuple[Path, str]) -> None:
    out, _ = site
    for page, names in EXPECTED.items():
        ids = _ids(out / "api" / page / "index.html")
        for name in names:
            assert name in ids, f"{name} not on api/{page}"
    text = (out / "api" / "analysis" / "index.html").read_text(encoding="utf-8")
    # check_dataset's docstring names robcal.sanity.check_handedness with a Sphinx role: a link
    assert re.search(r'<a [^>]*href="#robcal\.sanity\.check_handedness"', text)
    for html in (out / "api").rglob("index.html"):
        body = html.read_text(encoding="utf-8")
        assert not re.search(r":(func|class|mod|meth|data|attr):<code>", body), html
