"""Model evaluations run in workers with a time limit: a job that never returns is reported."""

import time

from reports.isolated import run_isolated


def _boom():
    raise RuntimeError("bad parameters")


def test_ok_error_and_timeout():
    """The hanging job sleeps 10 minutes; returning within 5 shows that its 1 s timeout cut it
    off rather than waiting it out. The bound is that generous on purpose (no timing claim on a
    loaded machine)."""
    t0 = time.perf_counter()
    res = run_isolated({"ok": lambda: 41 + 1, "err": _boom, "hang": lambda: time.sleep(600)}, workers=2, timeout=1.0)
    assert time.perf_counter() - t0 < 300
    assert res["ok"].status == "ok" and res["ok"].value == 42
    assert res["err"].status == "error" and "bad parameters" in res["err"].message
    assert res["hang"].status == "timeout"


def test_many_jobs_keep_their_keys():
    res = run_isolated({i: (lambda i=i: i * i) for i in range(20)}, workers=2, timeout=5.0)
    assert {k: v.value for k, v in res.items()} == {i: i * i for i in range(20)}
