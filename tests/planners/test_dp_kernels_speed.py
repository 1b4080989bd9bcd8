"""The compiled DP stage (``relax_stage``) against its numpy reference, and the transition search's pair order."""

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from covert_sumo import _kernels
from covert_sumo.config import UavLimits
from covert_sumo.planners.dp import _Labels, _StageCost, cone_pairs, relax_stage, relax_stage_reference


def _random_stage(rng):
    """Labels, candidates, stage cost terms, bins, beam, total turn [rad], limits and bearing limit [rad]."""
    n_l, n_c = int(rng.integers(1, 250)), int(rng.integers(1, 400))
    rows_prev, rows_cur = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    spread = float(rng.uniform(5, 80))
    cost = rng.uniform(-50, 50, n_l)
    if rng.uniform() < 0.4:
        cost = np.round(cost / 10.0) * 10.0  # many equal costs: the ties must break alike
    labels = _Labels(rng.uniform(-spread, spread, n_l), rng.uniform(-spread, spread, n_l),
                     rng.uniform(-math.pi, math.pi, n_l), cost,
                     rng.uniform(-math.pi, math.pi, (rows_prev, n_l)), rng.uniform(0, 100, (rows_prev, n_l)),
                     np.zeros(n_l, dtype=np.int64), rng.uniform(size=n_l) < float(rng.choice([0.0, 0.3, 1.0])))
    cx, cy = rng.uniform(-spread, spread, n_c), rng.uniform(-spread, spread, n_c)
    pairs = [(int(rng.integers(rows_prev)), int(rng.integers(rows_cur)), float(rng.uniform(0, 10)))
             for _ in range(int(rng.integers(0, 4)))]
    penalty = rng.uniform(0, 1e3, n_c) * (rng.uniform(size=n_c) < 0.5) if rng.uniform() < 0.4 else None
    stage = _StageCost(rng.uniform(-math.pi, math.pi, (rows_cur, n_c)), rng.uniform(0, 100, (rows_cur, n_c)), pairs,
                       float(rng.uniform(0, 100)), float(rng.choice([0.0, 1.0])), penalty)
    limits = UavLimits(slot_s=float(rng.choice([0.5, 1.0])), v_max=float(rng.uniform(5, 30)),  # few solver tables:
                       v_min=float(rng.choice([0.0, 2.0])), w_max=float(rng.choice([0.4, 1.0, 2.5])))  # fast test
    total_turn = limits.w_max * limits.slot_s
    cut = float(rng.uniform(0.5, 1.0)) * total_turn / 2.0 if rng.uniform() < 0.3 else None
    bins, beam = int(rng.integers(1, 17)), int(rng.choice([1, int(rng.integers(1, 300)), 10_000]))
    return labels, cx, cy, stage, bins, beam, total_turn, limits, cut


def _assert_identical(fast, ref):
    assert fast[0] == ref[0]
    for a, b in zip(fast[1:], ref[1:], strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("seed", range(300))
def test_compiled_stage_matches_reference_bit_for_bit(seed):
    """Same transitions count, and the same kept labels (indices, headings, costs, paper flags) in the same order."""
    rng = np.random.default_rng(seed)
    args = _random_stage(rng)
    _assert_identical(relax_stage(*args), relax_stage_reference(*args))


@pytest.mark.parametrize("seed", range(60))
def test_compiled_stage_is_the_same_for_any_number_of_parallel_parts(seed):
    """The candidates dealt to 1-7 searches by cell column (on numba's threads): the reference's result each time."""
    args = _random_stage(np.random.default_rng(3000 + seed))
    ref = relax_stage_reference(*args)
    for parts in range(1, 8):
        _assert_identical(relax_stage(*args, parts=parts), ref)


def test_off_the_main_thread_the_stage_runs_on_its_thread_alone_with_the_same_result(monkeypatch):
    """Two threads at once (as a Dask worker's tasks): the one-thread kernel, each stage the reference's."""
    stages = [_random_stage(np.random.default_rng(4000 + seed)) for seed in range(20)]
    refs = [relax_stage_reference(*args) for args in stages]
    parallel = _kernels.relax_stage
    monkeypatch.setattr(_kernels, "relax_stage", lambda *a: pytest.fail("the parallel kernel, off the main thread"))
    with ThreadPoolExecutor(2) as pool:
        outs = list(pool.map(lambda args: relax_stage(*args), stages))
    for out, ref in zip(outs, refs, strict=True):
        _assert_identical(out, ref)
    monkeypatch.setattr(_kernels, "relax_stage", parallel)
    _assert_identical(relax_stage(*stages[0]), refs[0])  # on the main thread: the parallel one


@pytest.mark.parametrize("seed", range(40))
def test_compiled_stage_keeps_numpys_nan_and_inf_semantics(seed):
    """A key with a NaN cost keeps no label (np.minimum.at then ==); infinite costs are kept like finite ones."""
    rng = np.random.default_rng(1000 + seed)
    labels, *rest = _random_stage(rng)
    cost = labels.cost.copy()
    odd = rng.uniform(size=len(cost)) < 0.2
    cost[odd] = rng.choice([np.nan, np.inf, -np.inf], int(odd.sum()))
    labels = _Labels(labels.x, labels.y, labels.heading, cost, labels.alpha, labels.dist, labels.parent, labels.paper)
    with np.errstate(invalid="ignore"):  # the reference compares NaN costs
        ref = relax_stage_reference(labels, *rest)
    for parts in (1, 3):
        fast = relax_stage(labels, *rest, parts=parts)
        assert fast[0] == ref[0]
        for a, b in zip(fast[1:], ref[1:], strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("seed", range(40))
def test_transition_search_orders_pairs_by_label_cell_index(seed):
    """cone_pairs' documented order: by label, then by cell of reach/4 [m], then by candidate index."""
    labels, cx, cy, _, _, _, total_turn, limits, cut = _random_stage(np.random.default_rng(2000 + seed))
    li, mj, _, _ = cone_pairs(labels, cx, cy, total_turn, limits, cut)
    cell = limits.v_max * limits.slot_s / 4.0
    ny = int((cy.max() - cy.min()) / cell) + 1
    cell_of = ((cx - cx.min()) / cell).astype(np.int64) * ny + ((cy - cy.min()) / cell).astype(np.int64)
    expected = np.lexsort((mj, cell_of[mj], li))
    assert np.array_equal(expected, np.arange(len(li)))
