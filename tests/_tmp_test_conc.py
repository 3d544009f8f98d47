import os, threading, time
import pytest
from prefect import flow, task
from prefect.cache_policies import NO_CACHE
from prefect.testing.utilities import prefect_test_harness
from collabot.config import RunnerOptions
from flows.runners import run_flow

@task(cache_policy=NO_CACHE)
def occupy(seconds: float):
    start = time.time(); time.sleep(seconds)
    return os.getpid(), threading.get_ident(), start, time.time()

@flow
def spread(count: int, seconds: float):
    return [f.result() for f in occupy.map([seconds] * count)]

def overlap(spans):
    events = sorted([(s, 1) for s, _ in spans] + [(e, -1) for _, e in spans], key=lambda x: (x[0], x[1]))
    most = now = 0
    for _, d in events:
        now += d; most = max(most, now)
    return most

@pytest.fixture(scope="module")
def server():
    with prefect_test_harness(server_startup_timeout=None):
        yield

@pytest.mark.parametrize(("kind", "workers", "count"), [("sequential", 1, 3), ("threads", 3, 6), ("processes", 2, 4)])
def test_c(server, kind, workers, count):
    t0 = time.time()
    out = run_flow(spread, RunnerOptions(kind=kind, workers=workers) if kind != "sequential" else RunnerOptions(), count, 1.0)
    pids = {o[0] for o in out}; threads = {(o[0], o[1]) for o in out}
    print(kind, time.time() - t0, len(pids), len(threads), overlap([(o[2], o[3]) for o in out]), os.getpid() in pids)
