"""The report's CSV tables (``bssrdf-ref report``: summary, ground truth, render errors) are read
by standard readers (issue 29, item 3): the header on line 1, one field per column in every row
for ``csv.DictReader`` and for ``numpy.genfromtxt(names=True)``, which knows neither quoting nor
a ``#`` inside a field."""

import csv
import io

import numpy as np

WRITTEN = ("summary.csv", "ground-truth.csv", "render-errors.csv")


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def test_every_report_csv_reads_with_dictreader_and_genfromtxt(tiny_report):
    out = tiny_report["out_dir"]
    found = sorted(p.name for p in out.rglob("*.csv"))
    assert set(WRITTEN) <= set(found), found
    for name in found:
        text = (out / name).read_text(encoding="utf-8")
        header = text.splitlines()[0].split(",")
        rows = list(csv.DictReader(io.StringIO(text)))
        assert rows and list(rows[0]) == header, name
        assert all(None not in r and all(v is not None for v in r.values()) for r in rows), name  # no ragged row
        table = np.genfromtxt(io.StringIO(text), names=True, delimiter=",", dtype=None, encoding="utf-8")
        table = np.atleast_1d(table)
        assert len(table.dtype.names) == len(header) and table.shape == (len(rows),), name
        for k, col in enumerate(header):
            want = [_number(r[col]) for r in rows]
            if all(w is not None for w in want):  # a numeric column: the same numbers
                np.testing.assert_array_equal(table[table.dtype.names[k]].astype(float), want, err_msg=f"{name} {col}")


def test_no_domain_note_would_need_quoting():
    """summary.csv's ``out_of_domain`` column holds the models' domain notes as they are: over the
    whole catalogue none holds a comma, a quote or a '#', which genfromtxt would split or cut."""
    import profiles
    from bssrdf_ref.models import get_model, model_names

    notes = {n for sc in profiles.scenes().values() for m in model_names()
             for n in get_model(m).domain_issues(sc.medium, sc.theta_i)}
    assert notes and not [n for n in notes if any(c in n for c in ',"#')]
