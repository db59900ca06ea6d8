"""A Ray cluster of several nodes on this machine, each node its own `ray start --block` process: what the
cluster tests and benchmarks run against, the way a real cluster is joined (`--engine ray --address`)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from bopask.errors import BopaskError


@dataclass(frozen=True)
class LocalCluster:
    """A running local cluster: the head's `address` (host:port), each node's `ray start` process, and the
    environment a driver joins it with (the nodes' own, with the cluster's token)."""

    address: str
    nodes: tuple[subprocess.Popen, ...]
    env: Mapping[str, str]


def free_port() -> int:
    """A TCP port free on loopback now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_start(args: list[str], log: Path, env: Mapping[str, str], timeout_s: float) -> subprocess.Popen:
    """`ray start --block ...` in its own process group (so it can be stopped as a group) but this process's
    session: with the kernel's autogroup scheduling each session shares the CPU as one, and a node in a
    session of its own would get a share apart from (on a busy machine, above) a local pool's; returns
    once it runs."""
    ray = str(Path(sys.executable).with_name("ray"))
    with open(log, "w") as f:
        p = subprocess.Popen([ray, "start", "--block", "--disable-usage-stats",
                              f"--dashboard-agent-listen-port={free_port()}", *args],
                             stdout=f, stderr=subprocess.STDOUT, env=dict(env), process_group=0)
    deadline = time.monotonic() + timeout_s
    while "Ray runtime started" not in log.read_text(errors="replace"):
        if p.poll() is not None or time.monotonic() > deadline:
            stop_nodes([p])
            raise BopaskError(f"ray start {' '.join(args)} did not come up in {timeout_s:.0f} s; see {log}")
        time.sleep(0.2)
    return p


def stop_nodes(nodes: list[subprocess.Popen] | tuple[subprocess.Popen, ...], grace_s: float = 15.0) -> None:
    """SIGTERM each node's process group (`ray start --block` then stops its node), SIGKILL what remains."""
    for p in nodes:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in nodes:
        try:
            p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait()


@contextmanager
def local_cluster(workdir: Path, n_nodes: int = 2, cpus_per_node: int = 1, env: Mapping[str, str] | None = None,
                  timeout_s: float = 120.0, object_store_bytes: int = 100_000_000) -> Iterator[LocalCluster]:
    """A head node and n_nodes - 1 more, each of `cpus_per_node` CPUs, their logs under workdir; stopped
    (every process of every node) on exit. env: the nodes' environment (their workers inherit it, e.g.
    PYTHONPATH); default this process's. Newer Ray (2.61) requires token authentication by default: the cluster
    has a fresh token of its own (RAY_AUTH_TOKEN in `env`), so no ~/.ray/auth_token is read or written."""
    import secrets
    import shutil
    import tempfile

    workdir.mkdir(parents=True, exist_ok=True)
    # Ray's session files hold unix sockets, whose paths must stay under 108 bytes: a short folder of its own
    session_dir = Path(tempfile.mkdtemp(prefix="bopask-ray-"))
    # RAY_worker_niceness=0: Ray's workers otherwise add 15 to their niceness, and on a machine shared with
    # other work get a fraction of a local pool worker's CPU (nice 19 weighs 15 against nice 10's 110)
    env = {**(env if env is not None else os.environ), "RAY_USAGE_STATS_ENABLED": "0",
           "RAY_AUTH_TOKEN": secrets.token_hex(32), "RAY_worker_niceness": "0"}
    port = free_port()
    common = [f"--num-cpus={cpus_per_node}", f"--object-store-memory={object_store_bytes}",
              "--node-ip-address=127.0.0.1"]
    nodes = [_ray_start(["--head", f"--port={port}", "--include-dashboard=false", f"--temp-dir={session_dir}",
                         *common], workdir / "node0.log", env, timeout_s)]
    try:
        address = f"127.0.0.1:{port}"
        for i in range(1, n_nodes):
            nodes.append(_ray_start([f"--address={address}", *common], workdir / f"node{i}.log", env, timeout_s))
        yield LocalCluster(address, tuple(nodes), env)
    finally:
        stop_nodes(nodes[::-1])
        shutil.rmtree(session_dir, ignore_errors=True)
