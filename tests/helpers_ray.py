"""A real local Ray cluster for tests and benchmarks: a head and further node
processes on this machine over the loopback address, ``num_cpus=1`` each, each
`ray start --block` in its own process group, stopped by that group's id (never
``ray stop``, which would end every Ray process on the machine)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class LocalCluster:
    def __init__(self, nodes: int = 2, cpus_per_node: int = 1, timeout: float = 120.0):
        self.nodes, self.cpus, self.timeout = nodes, cpus_per_node, timeout
        self.procs: list[subprocess.Popen] = []
        self.port = _free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.temp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")  # short: Ray's socket paths are limited
        # a loopback test cluster: no token (Ray 2.61 made token authentication the default
        # of `ray start`; the extra is pinned below it, this keeps the tests working past it)
        self.env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", RAY_AUTH_MODE="disabled")
        self.ray_cmd = str(Path(sys.executable).with_name("ray"))

    def _start(self, args: list[str]) -> None:
        self.procs.append(subprocess.Popen(
            [self.ray_cmd, "start", "--block", "--node-ip-address=127.0.0.1", f"--num-cpus={self.cpus}",
             "--disable-usage-stats", *args], env=self.env, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))

    def start(self) -> LocalCluster:
        import ray

        t0 = time.monotonic()
        self._start(["--head", f"--port={self.port}", "--include-dashboard=false", f"--temp-dir={self.temp}"])
        while True:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=0.5).close()
                break
            except OSError:
                if time.monotonic() - t0 > self.timeout or self.procs[0].poll() is not None:
                    self.stop()
                    raise RuntimeError("the Ray head did not start")
                time.sleep(0.1)
        for _ in range(self.nodes - 1):
            self._start([f"--address={self.address}"])
        ray.init(address=self.address, _node_ip_address="127.0.0.1", log_to_driver=False, configure_logging=False)
        while ray.cluster_resources().get("CPU", 0) < self.nodes * self.cpus:
            if time.monotonic() - t0 > self.timeout:
                self.stop()
                raise RuntimeError("the Ray nodes did not join")
            time.sleep(0.2)
        self.start_s = time.monotonic() - t0
        return self

    def stop(self) -> None:
        import ray

        ray.shutdown()
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)
        self.procs.clear()
