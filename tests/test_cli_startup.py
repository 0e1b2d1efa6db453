"""The command line starts at once (issue 16): registering the subcommands imports none of the
heavy modules; each is imported where a handler uses it. Each check runs in a fresh interpreter,
so that what this test process has imported already does not hide an import."""

import json
import subprocess
import sys

import pytest

from bssrdf_ref.cli import COMMANDS_GROUP
from bssrdf_ref.plugins import group_entry_points

#: modules of a second or more each that no registration may import
HEAVY = ("numba", "scipy.stats", "scipy.integrate", "scipy.special", "colour", "matplotlib", "dask", "distributed")

_PROBE = """
import argparse, json, sys
from bssrdf_ref.cli import Parser, add_model_commands
from bssrdf_ref.plugins import group_entry_points
p = Parser(prog="bssrdf-ref")
sub = p.add_subparsers(dest="command", parser_class=Parser)
add_model_commands(sub)
names = sys.argv[1:]
for ep in group_entry_points("{group}"):
    if ep.name in names:
        ep.load()(sub)
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in {roots} and
                        any(m == h or m.startswith(h + ".") for h in {heavy}))))
"""


def _heavy_after(*providers: str) -> list[str]:
    roots = sorted({h.split(".")[0] for h in HEAVY})
    code = _PROBE.format(group=COMMANDS_GROUP, roots=roots, heavy=list(HEAVY))
    out = subprocess.run([sys.executable, "-c", code, *providers], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_the_model_commands_register_without_heavy_imports():
    assert _heavy_after() == []


@pytest.mark.parametrize("provider", [ep.name for ep in group_entry_points(COMMANDS_GROUP)])
def test_each_provider_registers_without_heavy_imports(provider):
    assert _heavy_after(provider) == []


def test_the_probe_sees_a_heavy_import():
    """The probe itself: a registration that imports numba is caught."""
    code = _PROBE.format(group=COMMANDS_GROUP, roots=["numba"], heavy=["numba"]).replace(
        "names = sys.argv[1:]", "import montecarlo.kernel\nnames = sys.argv[1:]")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert "numba" in json.loads(out.stdout)


def test_listing_the_models_imports_no_model_module():
    """``bssrdf-ref models`` reads the built-in models' cards from their sources; the listing
    imports neither numba nor scipy."""
    code = ("import contextlib, io, json, sys\nfrom bssrdf_ref.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n    main(['models'])\n"
            "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'scipy'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == []


def test_model_cards_are_the_models_own_attributes():
    """Each built-in model's card, read from its source, is what the imported model says."""
    from bssrdf_ref.models import builtin_model_names, get_model
    from bssrdf_ref.models.cards import card_of, model_card

    for name in builtin_model_names():
        assert model_card(name) == card_of(get_model(name)), name
