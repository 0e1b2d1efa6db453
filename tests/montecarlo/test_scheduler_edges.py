"""``--scheduler`` at an address that is not a working dask scheduler, and Ctrl-C on a
LocalCluster run (issue 17, items 5 and 6). Every server here is one the test starts itself on
127.0.0.1; each command runs in a subprocess with a bounded timeout, so a hang fails the test
instead of stalling the suite."""

import http.server
import os
import signal
import socketserver
import subprocess
import sys
import threading
import time

import pytest

distributed = pytest.importorskip("distributed")

from montecarlo import Result  # noqa: E402

#: bound on one command: Python and numba start-up on a loaded 2-core machine, plus the 5 s probe
#: or the 10 s wait for a worker; today's hang goes past it
BOUND_S = 90


def _trace(address, tmp_path, extra=()):
    out = tmp_path / "r.npz"
    p = subprocess.run([sys.executable, "-m", "bssrdf_ref.cli", "trace", "--sigma-s", "1", "--sigma-a", "0.3",
                        "--photons", "6400", "--grid=-2.25:2.25:9", "--quiet", "--scheduler", address, *extra,
                        "--output", str(out)], capture_output=True, text=True, timeout=BOUND_S)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    return p, lines, out


@pytest.fixture()
def http_server():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield srv.server_address[1]
    srv.shutdown()
    srv.server_close()


class _SpeaksFirst(socketserver.BaseRequestHandler):
    """Answers every connection at once with an HTTP error, then reads what comes."""

    def handle(self):
        self.request.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
        self.request.settimeout(10)
        try:
            while self.request.recv(4096):
                pass
        except OSError:
            pass


@pytest.fixture()
def speaks_first():
    srv = socketserver.ThreadingTCPServer(("127.0.0.1", 0), _SpeaksFirst)
    srv.daemon_threads = True
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield srv.server_address[1]
    srv.shutdown()
    srv.server_close()


def test_a_plain_http_server_is_one_line_and_exit_2(http_server, tmp_path):
    p, lines, out = _trace(f"tcp://127.0.0.1:{http_server}", tmp_path)
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "not a dask scheduler" in lines[0] and lines[0].startswith("bssrdf-ref: error: --scheduler ")
    assert not out.exists()


def test_a_server_that_answers_in_another_protocol_is_one_line(speaks_first, tmp_path):
    """Today: distributed reads 'HTTP/1.1' as a frame length and fails allocating exabytes."""
    p, lines, out = _trace(f"tcp://127.0.0.1:{speaks_first}", tmp_path)
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "another protocol" in lines[0] and "HTTP/1.1" in lines[0]
    assert not out.exists()


def test_a_scheduler_with_no_workers_says_so(tmp_path):
    cluster = distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp", host="127.0.0.1",
                                       dashboard_address=None)
    try:
        p, lines, out = _trace(cluster.scheduler_address, tmp_path)
    finally:
        cluster.close()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "has no workers" in lines[0] and "waited" in lines[0] and "dask worker" in lines[0]
    assert not out.exists()


def test_threads_with_a_scheduler_are_refused_at_once(tmp_path, capsys):
    from bssrdf_ref.cli import main

    code = main(["trace", "--sigma-s", "1", "--sigma-a", "0.3", "--photons", "6400", "--quiet", "--threads", "2",
                 "--scheduler", "tcp://127.0.0.1:9", "--output", str(tmp_path / "r.npz")])
    err = capsys.readouterr().err
    assert code == 2 and "--threads" in err and "--scheduler" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_ctrl_c_on_a_local_cluster_is_one_line_that_says_what_was_saved(tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it, 40 s into a long run on
    ``--scheduler local``: one line on stderr, which names the saved partial run (or says that
    nothing was saved), and the run it names is there. Today: a traceback from every worker."""
    out = tmp_path / "big.npz"
    p = subprocess.Popen([sys.executable, "-m", "bssrdf_ref.cli", "trace", "--sigma-s", "1", "--sigma-a", "0.1",
                          "--photons", "100000000", "--quiet", "--scheduler", "local", "--output", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        time.sleep(40.0)
        assert p.poll() is None, p.communicate()
        os.killpg(p.pid, signal.SIGINT)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert p.returncode == 130 and len(lines) == 1, stderr
    if out.exists():
        assert str(out) in lines[0] and "partial run" in lines[0]
        assert Result.load(out).partial
        assert " on 0 dask workers" not in stdout
    else:
        assert "nothing was saved" in lines[0]


def _tasks_known(dask_scheduler):
    return len(dask_scheduler.tasks)


@pytest.mark.slow
@pytest.mark.parametrize("when", ["busy", "after_one"])
def test_a_cluster_left_without_workers_stops_the_run_and_says_so(monkeypatch, when):
    """Every worker leaves while the run's tasks are queued (``cluster.scale(0)``: no nanny brings
    them back): the scheduler would wait forever; the run stops after LOST_WAIT_S (2 s here) with
    the batches that had finished, marked partial and saying why, or, when none had, raises
    WorkersLost. ``busy``: the workers leave as soon as they hold a task (either outcome);
    ``after_one``: once the scheduler has forgotten a task, i.e. the run collected its batch (a
    partial run). Today the run waits for a worker with no word."""
    import montecarlo.distributed as md
    from bssrdf_ref import Medium
    from montecarlo import PlaneStrip, TallySpec, simulate

    monkeypatch.setattr(md, "LOST_WAIT_S", 2.0, raising=False)
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None)
    c = distributed.Client(cluster)
    done = threading.Event()

    def leave_when_busy():  # an event, not a clock: the workers leave while they hold tasks of the run
        most = 0
        while not done.is_set():
            known = c.run_on_scheduler(_tasks_known)
            most = max(most, known)
            ready = any(c.processing().values()) if when == "busy" else 0 < known < most
            if ready:
                cluster.scale(0)
                return
            done.wait(0.05)

    watcher = threading.Thread(target=leave_when_busy, daemon=True)
    result = {}

    def run():
        try:
            result["res"] = simulate(Medium(1.0, 0.01), 0.0, 6_400_000, 1, progress=False, client=c,
                                     tallies=TallySpec(plane_strip=PlaneStrip((-4.25, 4.25, 17))))
        except getattr(md, "WorkersLost", RuntimeError) as exc:
            result["lost"] = str(exc)

    try:
        watcher.start()
        t = threading.Thread(target=run, daemon=True)
        t.start()
        t.join(BOUND_S)
        done.set()
        assert not t.is_alive(), "the run still waits for a worker"
    finally:
        c.close()
        cluster.close()
    print("partial run" if "res" in result else "nothing finished")
    if when == "after_one":
        assert "res" in result, result
    if "res" in result:
        res = result["res"]
        assert res.partial and "no worker for 2 s" in res.stats["ran_on"]["lost"]
        assert 0 < res.photons < 6_400_000
    else:
        assert "no worker for 2 s" in result["lost"]
