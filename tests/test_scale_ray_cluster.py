"""A real two-node Ray cluster on this machine (`ray start --head` and `ray start --address`, each its own
process, started and stopped here): `generate --engine ray --address` writes the bytes a local run writes,
and a unit whose worker is killed with SIGKILL is retried on a fresh one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from tests.conftest import REPO

from bopask.qa.config import GenerateConfig
from bopask.qa.generate import generate
from helpers_cluster import local_cluster
from helpers_scale import tree_digest

pytestmark = pytest.mark.slow
TYPES = ("pose", "spatial", "depth", "grasp")


def _busy_unit_workers(nodes: tuple[subprocess.Popen, ...]) -> list[int]:
    """pids of the cluster's unit actors running a batch now (Ray titles them so), found under its nodes."""
    import psutil

    pids = []
    for n in nodes:
        try:
            procs = psutil.Process(n.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            continue
        for c in procs:
            try:
                title = " ".join(c.cmdline())
            except psutil.Error:
                continue
            if title.startswith("ray::UnitActor.run"):
                pids.append(c.pid)
    return pids


def _cmd(root: Path, out: Path, address: str) -> list[str]:
    return [sys.executable, "-m", "bopask.cli", "generate", str(root), "--split", "test", "--out", str(out),
            "--seed", "3", "--types", ",".join(TYPES), "--no-progress", "--engine", "ray", "--address", address,
            "--json"]


def test_two_node_cluster_same_bytes_and_retries_a_dead_worker(tmp_path: Path) -> None:
    from bopask.synth import SynthConfig, synth

    root = synth(SynthConfig(out=tmp_path / "synth", scenes=6, frames=2, objects=4, seed=5, width=320, height=240))
    generate(GenerateConfig(root=root, split="test", out=tmp_path / "local", seed=3, progress=False, types=TYPES))
    ref = tree_digest(tmp_path / "local")
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    with local_cluster(tmp_path / "cluster", n_nodes=2, env=env) as cluster:
        address, nodes, env = cluster.address, cluster.nodes, dict(cluster.env)  # the driver needs the token
        p = subprocess.run(_cmd(root, tmp_path / "ray", address), capture_output=True, text=True, env=env, timeout=600)
        assert p.returncode == 0, p.stderr[-3000:]
        m = json.loads(p.stdout)
        assert m["run"]["units_retried"] == 0
        assert tree_digest(tmp_path / "ray") == ref

        run = subprocess.Popen(_cmd(root, tmp_path / "killed", address), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=env)
        try:
            killed = None
            deadline = time.time() + 300
            while killed is None and run.poll() is None and time.time() < deadline:
                busy = _busy_unit_workers(nodes)
                if busy:
                    killed = busy[0]
                    os.kill(killed, signal.SIGKILL)
                time.sleep(0.02)
            out, err = run.communicate(timeout=600)
        finally:  # a driver left running on a failure would outlive the cluster it waits for
            if run.poll() is None:
                run.kill()
                run.wait()
        assert killed is not None, "no unit worker was seen running a batch"
        assert run.returncode == 0, err[-3000:]
        assert json.loads(out)["run"]["units_retried"] >= 1
        assert tree_digest(tmp_path / "killed") == ref
