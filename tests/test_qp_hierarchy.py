"""The hierarchy's levels (uamqp/qp/hierarchy.py) against the one exact-penalty QP
(uamqp/qp/formulation.py), both solved by the exact DAQP: the last row level is the one QP
restricted, so where the torque rows must relax (the tracking rows still hold) its answer is
the one QP's optimum, to round-off; a level's f weight is 1 / its rows' L1 weight; the
one-QP mode is the one QP on every draw; the modes alternate as :meth:`finish` says."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from uamqp.qp.formulation import Row, StepQp

daqp = pytest.importorskip("daqp")
from uamqp.qp.backends import DaqpBackend  # noqa: E402
from uamqp.qp.hierarchy import HierarchyQp  # noqa: E402

W_TRACK, W_TAU, EPS = 1e6, 1e4, 1e-4


def _rows() -> list[Row]:
    return [Row("track", "hard", W_TRACK), Row("track", "hard", W_TRACK),
            Row("torque", "hard", W_TAU), Row("torque", "bounded", W_TAU, beta=2e-3)]


def _problem(seed: int):
    """n = 4: two tracking rows and two torque rows that cannot all hold with them."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(4, 4))
    A[2:] *= 5e-3  # torque rows |f_a| ~ 5e-3 kg m^2 (the planar arms' scale)
    A[3] = A[2] + 1e-3 * rng.normal(size=4)  # nearly parallel: both cannot hold
    r = np.concatenate([0.1 * rng.normal(size=2), [1e-3, -2e-3]])
    lower, upper = -np.full(4, 0.8), np.full(4, 0.8)
    c_dq = -0.2 * rng.normal(size=4)  # c = -W dq_0
    return A, r, lower, upper, c_dq


def _strong(seed: int):
    """The same with torque rows 900x stronger (|a| ~ 4.5, the effort rows' scale in N m)
    and a box of 0.03 rad/s: tracking relaxes and trades against the torque rows."""
    A, r, lower, upper, c_dq = _problem(seed)
    A[2:] *= 900.0
    return A, r, -np.full(4, 0.03), np.full(4, 0.03), c_dq


def _hierarchy(rows, w, first="levels"):
    """The hierarchy on DAQP; by default the row levels first (what most tests here pin)."""
    kinds = [1 if r.kind == "track" else 2 for r in rows]
    return HierarchyQp(4, [r.beta for r in rows], kinds, [r.quad for r in rows], w, EPS,
                       DaqpBackend, 200, 0, l1=[r.l1 for r in rows], first=first)


@pytest.mark.parametrize("seed", range(12))
def test_last_row_level_is_the_one_qp(seed):
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    A, r, lower, upper, c_dq = _problem(seed)
    one = StepQp(4, rows, w, [DaqpBackend], eps=EPS, shortcut=False)
    ans = one.solve(A, r, lower, upper, c_dq)
    assert ans.dq is not None, ans.reason
    h = _hierarchy(rows, w)
    dq, why = h.solve(A, r, lower, upper, c_dq, None, None)
    assert dq is not None, why
    e_track = np.abs(ans.residual[:2])
    if e_track.max() > 1e-8:  # tracking relaxed: the torque rows may move it (not exact)
        pytest.skip("tracking relaxed on this draw")
    assert np.max(np.abs(dq - ans.dq)) <= 1e-9, (dq, ans.dq, ans.status)


def _one_qp(rows, w, problem):
    """(the problem, the one exact-penalty QP's answer by DAQP) of a draw."""
    A, r, lower, upper, c_dq = problem
    return problem, StepQp(4, rows, w, [DaqpBackend], eps=EPS, shortcut=False).solve(
        A, r, lower, upper, c_dq)


def test_some_draws_relax_torque():
    """The draws above exercise the case that matters: torque rows relaxed (a row level
    whose f weight is not 1 / w_tau answers differently there)."""
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    relaxed = 0
    for seed in range(12):
        _, ans = _one_qp(rows, w, _problem(seed))
        relaxed += ans.status.value == "torque_relaxed"
    assert relaxed >= 6


def test_level_weights():
    rows, w = _rows(), np.ones(4)
    h = _hierarchy(rows, w)
    assert [lv.mu for lv in h.levels] == [1.0 / W_TRACK, 1.0 / W_TAU]
    lv = h.levels[1]  # torque rows: slack costs 1 and eps (relative weight 1)
    assert np.allclose(lv.c[4:], 1.0) and np.allclose(lv.diag[4:], EPS)
    one = h.one  # every row: the one QP / w_track (torque slacks at w_tau / w_track)
    assert one.mu == 1.0 / W_TRACK and one.prior == []
    rel = np.array([1.0, 1.0, W_TAU / W_TRACK, W_TAU / W_TRACK])
    assert np.allclose(one.c[4:], np.tile(rel, 2)) and np.allclose(one.diag[4:],
                                                                      EPS * np.tile(rel, 2))


@pytest.mark.parametrize("draw", [_problem, _strong])
@pytest.mark.parametrize("seed", range(12))
def test_one_qp_mode_is_the_one_qp(seed, draw):
    """The one-QP mode (every row in one level, divided by w_track) is the one QP on every
    draw, tracking relaxed or not (where the row levels are not: the torque rows move the
    relaxed tracking residual)."""
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    (A, r, lower, upper, c_dq), ans = _one_qp(rows, w, draw(seed))
    h = _hierarchy(rows, w)
    h.mode = "one"
    dq, why = h.solve(A, r, lower, upper, c_dq, None, None)
    assert dq is not None, why
    assert h.one.solved and not any(lv.solved for lv in h.levels)
    assert np.max(np.abs(dq - ans.dq)) <= 1e-9, (dq, ans.dq, ans.status)


def test_some_draws_relax_tracking_where_the_row_levels_differ():
    """The draws above include steps where tracking relaxes and the row levels' answer is not
    the one QP's (the case the one-QP mode exists for)."""
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    differ = 0
    for seed in range(12):
        (A, r, lower, upper, c_dq), ans = _one_qp(rows, w, _strong(seed))
        dq, _ = _hierarchy(rows, w).solve(A, r, lower, upper, c_dq, None, None)
        differ += bool(np.max(np.abs(dq - ans.dq)) > 1e-6)
    assert differ >= 1


def test_finish_tries_the_other_mode_once_and_a_certified_answer_keeps_it():
    """finish() answers the step by the other mode; that mode is the next step's first try
    only once the caller certifies its answer (certified()); an uncertified one is not."""
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    A, r, lower, upper, c_dq = _problem(0)
    h = _hierarchy(rows, w)
    assert h.mode == "levels"
    h.solve(A, r, lower, upper, c_dq, None, None)
    assert all(lv.solved for lv in h.levels) and not h.one.solved
    dq, _ = h.finish()  # the step's answer was not certified: the one QP
    assert dq is not None and h.one.solved and h.mode == "levels"  # not certified either
    dq, why = h.finish()  # both tried on this step
    assert dq is None and "both" in why
    h.solve(A, r, lower, upper, c_dq, None, None)  # the next step: the levels again
    assert h.levels[-1].solved and not h.one.solved  # (level 1 skipped: its rows held)
    h.finish()
    h.certified()  # the one QP's answer certified: the next step starts with it
    assert h.mode == "one"
    h.solve(A, r, lower, upper, c_dq, None, None)
    assert h.one.solved and not any(lv.solved for lv in h.levels)
    h.reset()
    assert h.mode == "levels"


def test_the_one_qp_is_the_default_first_mode_and_the_levels_the_second():
    """By default a step tries the one QP alone (one backend solve); where its answer is not
    certified, finish() runs the row levels, the mode once certified; reset() returns to
    the one QP. A first mode of another name is an error naming both."""
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    A, r, lower, upper, c_dq = _problem(0)
    kinds = [1 if r_.kind == "track" else 2 for r_ in rows]
    h = HierarchyQp(4, [r_.beta for r_ in rows], kinds, [r_.quad for r_ in rows], w, EPS,
                    DaqpBackend, 200, 0, l1=[r_.l1 for r_ in rows])
    assert h.mode == "one"
    dq, _ = h.solve(A, r, lower, upper, c_dq, None, None)
    assert h.one.solved and not any(lv.solved for lv in h.levels)
    ans = StepQp(4, rows, w, [DaqpBackend], eps=EPS, shortcut=False).solve(
        A, r, lower, upper, c_dq)
    assert np.max(np.abs(dq - ans.dq)) <= 1e-9  # the one QP's optimum
    dq, _ = h.finish()
    assert dq is not None and all(lv.solved for lv in h.levels) and h.mode == "one"
    h.certified()
    assert h.mode == "levels"
    h.reset()
    assert h.mode == "one"
    with pytest.raises(ValueError, match="'levels', 'one'"):
        _hierarchy(rows, w, first="lexicographic")


class _NanOnce(DaqpBackend):
    """DAQP whose first answer (over all its instances) is NaN, as ProxQP's iterate can be;
    counts the resets."""

    resets = calls = 0

    def reset(self):
        type(self).resets += 1

    def solve(self):
        type(self).calls += 1
        x, why = super().solve()
        return (np.full_like(x, np.nan), why) if type(self).calls == 1 else (x, why)


def test_non_finite_level_resets_its_workspace_and_the_other_mode_answers():
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    A, r, lower, upper, c_dq = _problem(1)
    _NanOnce.resets = _NanOnce.calls = 0
    kinds = [1 if r_.kind == "track" else 2 for r_ in rows]
    h = HierarchyQp(4, [r_.beta for r_ in rows], kinds, [r_.quad for r_ in rows], w, EPS,
                    _NanOnce, 200, 0, l1=[r_.l1 for r_ in rows], first="levels")
    dq, why = h.solve(A, r, lower, upper, c_dq, None, None)  # level 1 NaN: the one QP answers
    assert _NanOnce.resets == 1 and h.mode == "levels" and h.one.solved, why
    h.certified()
    assert h.mode == "one"
    ans = StepQp(4, rows, w, [DaqpBackend], eps=EPS, shortcut=False).solve(
        A, r, lower, upper, c_dq)
    assert np.max(np.abs(dq - ans.dq)) <= 1e-9


def test_tracking_level_skipped_only_where_the_tracking_rows_provably_hold():
    """After a step whose tracking rows held, the next step runs the torque level with them
    held (no level 1): the same answer as the full levels where they can hold; where they
    cannot (a box too small), that attempt is infeasible and the full levels run."""
    rows, w = _rows(), np.array([1.0, 2.0, 1.0, 0.5])
    found = False
    for seed in range(12):
        A, r, lower, upper, c_dq = _problem(seed)
        full = _hierarchy(rows, w)
        ref, _ = full.solve(A, r, lower, upper, c_dq, None, None)
        if not full._held:
            continue
        found = True
        dq, why = full.solve(A, r, lower, upper, c_dq, None, None)  # skips level 1
        assert not full.levels[0].solved and full.levels[1].solved, why
        np.testing.assert_allclose(dq, ref, atol=1e-12)
        tight = (-np.full(4, 1e-3), np.full(4, 1e-3))  # tracking cannot hold here
        dq, why = full.solve(A, 10 * r, *tight, c_dq, None, None)
        fresh, _ = _hierarchy(rows, w).solve(A, 10 * r, *tight, c_dq, None, None)
        assert full.levels[0].solved and not full._held, why
        np.testing.assert_allclose(dq, fresh, atol=1e-12)
    assert found


# --- the glue pinned bitwise: a saved sequence of hierarchy calls -----------------------------
# tests/data/hierarchy_replay.npz holds sequences of HierarchyQp calls (solve with the step's
# arrays, finish, reset; windows of spatial/arm7_rotor_strike, spatial/hextilt_rotor_strike and
# spatial/paper_load_picking_heavy around their mode switches and G resizes, recorded from the
# planner, and a synthetic layout with soft, actuator and interleaved rows) and the answers of
# the hierarchy before its glue was rewritten in place (main at 67d5703), with DAQP and OSQP on
# the levels. The mode then changed at finish() (now only at certified(): the replay calls it
# where the recording's finish() changed the mode, so the glue runs the recorded sequence).
# A change of the glue must give the same bits; re-record (``python
# tests/test_qp_hierarchy.py --record``) only for a change that is meant to change answers.

REPLAY = Path(__file__).parent / "data" / "hierarchy_replay.npz"
REPLAY_CASES = ("arm7_rotor_strike", "hextilt_rotor_strike", "paper_load_picking_heavy",
                "synthetic")
SOLVE, FINISH, RESET = 0, 1, 2


def _replay(data, case: str, factory, cls=HierarchyQp) -> dict[str, np.ndarray]:
    """Run the saved calls of ``case``: per call dq (NaN where none), why, mode, iterations."""
    a = json.loads(str(data[f"{case}.init"]))
    h = cls(a["n"], a["beta"], a["kinds"], a["quad"], np.array(a["weights"]), a["eps"],
            factory, a["max_iter"], a["max_ineq"], l1=a["l1"], first="levels")  # as recorded
    ops, g = data[f"{case}.ops"], data[f"{case}.g"]
    N = ops.size
    out = {"dq": np.full((N, a["n"]), np.nan), "why": [], "mode": [], "its": np.zeros(N)}
    for i in range(N):
        dq, why = None, "reset"
        if ops[i] == SOLVE:
            h.resize(int(data[f"{case}.max_ineq"][i]))
            G = h_ = None
            if g[i] > 0:
                G, h_ = data[f"{case}.G"][i, :g[i]], data[f"{case}.h"][i, :g[i]]
            dq, why = h.solve(*(data[f"{case}.{k}"][i] for k in ("A", "r", "lower", "upper",
                                                                   "c_dq")), G, h_)
            if len(h._tried) > 1:  # the step ran both modes (as recorded: the second kept)
                h.certified()
        elif ops[i] == FINISH:
            dq, why = h.finish()
            h.certified()  # recorded when finish() made its mode the next steps' first try
        else:
            h.reset()
        if dq is not None:
            out["dq"][i] = dq
        out["why"].append(why)
        out["mode"].append(h.mode)
        out["its"][i] = h.iterations
    return {k: np.asarray(v) for k, v in out.items()}


def _replay_backends():
    from uamqp.qp.backends import OsqpBackend

    # recorded with the daqp wheel: the kernel's build of DAQP rounds differently
    # (tests/test_kernel_daqp.py pins the two)
    yield "daqp", functools.partial(DaqpBackend, compiled=False)
    try:
        import osqp  # noqa: F401
    except ImportError:
        return
    # recorded when OSQP's cap was 2 x the method's max_iter (the saved max_iter: 200)
    yield "osqp", lambda problem, max_iter: OsqpBackend(problem, 2 * max_iter)


@pytest.mark.parametrize("case", REPLAY_CASES)
def test_glue_gives_the_saved_answers_bitwise(case):
    """The saved sequence, replayed: every dq bit, reason, mode and iteration count as saved
    (DAQP, and OSQP where its version is the recorded one: both deterministic)."""
    data = np.load(REPLAY)
    ran = 0
    for name, factory in _replay_backends():
        key = f"{case}.{name}"
        if name == "osqp":
            import osqp

            if str(data[f"{key}.version"]) != osqp.__version__:
                continue
        got = _replay(data, case, factory)
        ran += 1
        assert got["dq"].tobytes() == data[f"{key}.dq"].tobytes(), name
        assert got["why"].tolist() == data[f"{key}.why"].tolist(), name
        assert got["mode"].tolist() == data[f"{key}.mode"].tolist(), name
        np.testing.assert_array_equal(got["its"], data[f"{key}.its"])
    assert ran >= 1


def test_saved_sequence_exercises_the_glue():
    """The saved calls reach what the glue does: mode switches both ways, a skipped tracking
    level, G rows growing and shrinking, a resize, failures named."""
    data = np.load(REPLAY)
    modes, g_rows, resized = set(), set(), False
    for case in REPLAY_CASES:
        modes |= set(data[f"{case}.daqp.mode"].tolist())
        g = data[f"{case}.g"]
        g_rows |= set(g[g >= 0].tolist())
        mi = data[f"{case}.max_ineq"]
        resized |= len(set(mi[mi >= 0].tolist())) > 1
    assert modes == {"levels", "one"} and len(g_rows) >= 3 and resized
    assert any("both" in w for w in data["synthetic.daqp.why"].tolist())


def _record(cls=HierarchyQp) -> None:
    """Rewrite the saved answers of REPLAY with ``cls`` (inputs kept)."""
    data = dict(np.load(REPLAY))
    for case in REPLAY_CASES:
        for name, factory in _replay_backends():
            got = _replay(data, case, factory, cls)
            for k, v in got.items():
                data[f"{case}.{name}.{k}"] = v
            if name == "osqp":
                import osqp

                data[f"{case}.{name}.version"] = np.array(osqp.__version__)
    np.savez_compressed(REPLAY, **data)


if __name__ == "__main__" and "--record" in sys.argv:
    _record()
