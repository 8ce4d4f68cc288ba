"""The mutation report's statistics (``benchmarks/mutation.py``), without running mutmut."""

from __future__ import annotations

import pytest

from benchmarks import mutation as mutation_module


@pytest.fixture(scope="module")
def mutation():
    return mutation_module


def test_wilson_interval_matches_its_formula(mutation):
    k, n, z = 85, 120, 1.96
    p = k / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * (p * (1 - p) / n + z**2 / (4 * n**2)) ** 0.5
    assert mutation.wilson(k, n) == pytest.approx((centre - half, centre + half))
    assert mutation.wilson(0, 10)[0] == 0.0 and mutation.wilson(10, 10)[1] == 1.0


def test_sample_is_seeded_uniform_and_the_score_counts_untested_mutants_as_alive(mutation):
    names = [f"quadtrot_env.gait.x_f__mutmut_{i}" for i in range(1, 51)]
    names += [f"controllers.pi_attitude.x_g__mutmut_{i}" for i in range(1, 51)]
    a, b = mutation.draw(names, 10, seed=3), mutation.draw(names, 10, seed=3)
    assert a == b and len(set(a)) == 10 and set(a) <= set(names) and a != mutation.draw(names, 10, seed=4)
    assert mutation.draw(names, 0, seed=3) == names
    statuses = dict.fromkeys(names, "killed") | {names[0]: "survived", names[1]: "no tests", names[2]: "timeout"}
    result = mutation.summarise(statuses, names, {})
    assert result["mutants_tested"] == 100 and result["score"] == pytest.approx(98 / 100)
    assert result["modules"]["quadtrot_env.gait"]["score"] == pytest.approx(48 / 50)
    assert result["survivors"] == {"quadtrot_env.gait": [names[0]]}
