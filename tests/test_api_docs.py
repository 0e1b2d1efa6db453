"""The API reference (``make docs``, issue 29 item 4) builds without a warning, and documents the
public interface with the docstrings' examples.

The build is Sphinx with numpydoc (docs/api/conf.py), run with warnings as errors into a temporary
directory; the sources are copied there first, so that the pages Sphinx writes for each object
(autosummary's ``generated/``) do not land in the checkout. Then:

- every listed object (the model interface, each built-in model, ``Medium``, the geometries,
  ``simulate``, ``Result``, ``TallySpec`` and its tallies, ``Target``, the variance techniques,
  ``profiles.load``, ``scene``/``scenes``, ``compare``/``compare_model``) has its own page, and the
  object's entry (its HTML anchor) is on it;
- every ``>>>`` line of the docstrings on a page (the object's, its methods', the module's on a
  package or model page) is on the rendered page: an example that a docstring section the
  renderer dropped, or a page left out, would lose fails here.

It takes about 20 s (Sphinx imports every documented module), so it is a slow test; ``make
test-all`` installs the ``docs`` extra it needs.
"""

import html
import importlib
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "docs" / "api"

#: the objects that must each have a page of their own: generated/<name>.html
OBJECTS = [
    "bssrdf_ref.Medium", "bssrdf_ref.geometry.HalfSpace", "bssrdf_ref.geometry.Slab",
    "bssrdf_ref.models.Model", "bssrdf_ref.models.RadialModel", "bssrdf_ref.models.DomainWarning",
    "bssrdf_ref.models.get_model",
    "montecarlo.simulate", "montecarlo.Result", "montecarlo.Target", "montecarlo.TallySpec",
    "montecarlo.PlaneNEE", "montecarlo.PlaneStrip", "montecarlo.PlaneSector", "montecarlo.Radial", "montecarlo.Map2D",
    "montecarlo.DirectionHist", "montecarlo.DirectionByPosition", "montecarlo.ExitAngles", "montecarlo.UniformGrid",
    "montecarlo.variance.Splitting", "montecarlo.variance.AdjointWindows", "montecarlo.variance.PilotWindows",
    "montecarlo.variance.DwivediWalk", "montecarlo.variance.StoredWindows", "montecarlo.variance.WeightWindows",
    "profiles.load", "profiles.scene", "profiles.scenes", "profiles.compare", "profiles.compare_model",
]
#: the packages whose docstring (and its examples) opens a page of the reference
PACKAGE_PAGES = {"bssrdf_ref": "medium.html", "bssrdf_ref.geometry": "medium.html", "bssrdf_ref.models": "models.html",
                 "montecarlo": "montecarlo.html", "montecarlo.variance": "variance.html", "profiles": "profiles.html"}


def _resolve(name: str):
    module, attr = name.rsplit(".", 1)
    return getattr(importlib.import_module(module), attr)


def builtin_model_modules() -> list[str]:
    """The module of each built-in model: each is a page (``generated/<module>.html``)."""
    from bssrdf_ref import models

    return [type(models.get_model(n)).__module__ for n in models.builtin_model_names()]


def page_text(path: Path) -> str:
    """The text of an HTML page as a reader sees it: tags dropped, entities decoded, blanks collapsed."""
    text = html.unescape(re.sub(r"<[^>]+>", "", path.read_text(encoding="utf-8")))
    return " ".join(text.split())


def example_lines(doc: str | None) -> list[str]:
    """The code of each ``>>>`` line of a docstring, blanks collapsed."""
    return [" ".join(m.group(1).split()) for m in re.finditer(r"^\s*>>> (.+)$", doc or "", re.M)]


def docstrings_of(obj) -> list[str]:
    """The docstrings a page of ``obj`` shows: its own and, for a class, its public members'."""
    docs = [inspect.getdoc(obj) or ""]
    if inspect.isclass(obj):
        for name, member in vars(obj).items():
            member = getattr(member, "__func__", member)  # a classmethod's or staticmethod's function
            if not name.startswith("_") and (inspect.isfunction(member) or isinstance(member, property)):
                docs.append(inspect.getdoc(member) or "")
    return docs


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    pytest.importorskip("sphinx", reason="the docs extra: pip install -c constraints.txt -e '.[docs]'")
    pytest.importorskip("numpydoc", reason="the docs extra: pip install -c constraints.txt -e '.[docs]'")
    work = tmp_path_factory.mktemp("docs")
    src, out = work / "src", work / "html"
    shutil.copytree(SOURCE, src, ignore=shutil.ignore_patterns("generated", "_build"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(src), str(out)],
                         capture_output=True, text=True, env=env, timeout=900)
    assert run.returncode == 0, f"the API reference does not build cleanly:\n{run.stderr[-6000:]}"
    return out


def test_every_listed_object_has_its_page(site):
    missing = [n for n in OBJECTS if not (site / "generated" / f"{n}.html").is_file()]
    assert not missing, f"no page for {missing}"
    for name in OBJECTS:
        page = (site / "generated" / f"{name}.html").read_text(encoding="utf-8")
        assert f'id="{name}"' in page, f"the page of {name} does not document it"


def test_every_builtin_model_has_its_page(site):
    from bssrdf_ref import models

    for name in models.builtin_model_names():
        cls = type(models.get_model(name))
        path = site / "generated" / f"{cls.__module__}.html"
        assert path.is_file(), f"no page for model {name} ({cls.__module__})"
        page = path.read_text(encoding="utf-8")
        assert f'id="{cls.__module__}.{cls.__name__}"' in page, f"the page of model {name} does not document {cls.__name__}"


def test_the_docstrings_examples_are_on_the_pages(site):
    pages = {site / "generated" / f"{n}.html": docstrings_of(_resolve(n)) for n in OBJECTS}
    for module in builtin_model_modules():
        mod = importlib.import_module(module)
        pages[site / "generated" / f"{module}.html"] = [inspect.getdoc(mod)] + [
            d for n in getattr(mod, "__all__", ()) if inspect.isclass(getattr(mod, n)) or inspect.isfunction(getattr(mod, n))
            for d in docstrings_of(getattr(mod, n))]
    for module, page in PACKAGE_PAGES.items():
        pages.setdefault(site / page, []).append(inspect.getdoc(importlib.import_module(module)))
    checked, lost = 0, []
    for path, docs in pages.items():
        text = page_text(path)
        for line in (ln for d in docs for ln in example_lines(d)):
            checked += 1
            if line not in text:
                lost.append(f"{path.name}: >>> {line}")
    assert checked >= 20, f"only {checked} example lines found: the docstrings or this check changed"
    assert not lost, "examples missing from the rendered pages:\n" + "\n".join(lost)
