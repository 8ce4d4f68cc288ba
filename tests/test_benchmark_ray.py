"""``quadtrot benchmark --ray``: a local Ray and a two-node test cluster score as the serial run, bit
for bit (two short episodes). Skipped where Ray (the ``cluster`` extra) is not installed."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_benchmark import dumped, tiny  # pytest puts tests/ on the path

from quadtrot_env.benchmark import policies, runner

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.slow


def test_ray_local_and_a_two_node_cluster_score_as_the_serial_run(tmp_path: Path) -> None:
    from ray.cluster_utils import Cluster

    suite, specs = tiny(), [policies.resolve("pi")]
    serial = runner.run_suite(suite, specs, tmp_path / "serial", progress=False)
    local = runner.run_suite(suite, specs, tmp_path / "local", use_ray=True, progress=False)
    assert dumped(local) == dumped(serial)
    assert not ray.is_initialized()  # the run shut down the Ray it started
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    try:
        two = runner.run_suite(
            suite, specs, tmp_path / "cluster", use_ray=True, ray_address=cluster.address, progress=False
        )
    finally:
        cluster.shutdown()
    assert dumped(two) == dumped(serial)
