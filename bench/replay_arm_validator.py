"""Record the edge batches the UR5 validator gets during belief RRT* plans, then replay them.

``record`` plans as ``bench_arm_validator.py`` does (the demo's planner, one plan per seed) and
pickles every ``validate_many`` call's edges and start configurations. ``replay`` checks those
batches again with the tree on ``PYTHONPATH``: the best wall and CPU time per edge over
``--repeats`` passes, a cProfile of one pass with ``--profile``, and the verdicts (reason and the
bytes of ``q_end``) pickled, so two trees' verdicts can be compared exactly with ``compare``.

    PYTHONPATH=$PWD .venv/bin/python bench/replay_arm_validator.py record batches.pkl --seeds 0 1
    PYTHONPATH=$PWD .venv/bin/python bench/replay_arm_validator.py replay batches.pkl mine.pkl
    .venv/bin/python bench/replay_arm_validator.py compare theirs.pkl mine.pkl
"""

from __future__ import annotations

import argparse
import cProfile
import pickle
import pstats
import time
from collections.abc import Sequence

import numpy as np
from bench_arm_validator import pipeline

from imu_ipp_ros.core.arm.config import load_arm_settings
from imu_ipp_ros.core.arm.validator import ArmEdgeValidator
from imu_ipp_ros.core.config import config_path
from imu_ipp_ros.core.planning.validity import EdgeVerdict
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

Batch = tuple[list[Trajectory], list[np.ndarray | None]]


def record(path: str, nodes: int, seeds: Sequence[int]) -> None:
    batches: list[Batch] = []
    many = ArmEdgeValidator.validate_many

    def recorded(
        v: ArmEdgeValidator, trajs: Sequence[Trajectory], qs: Sequence[np.ndarray | None]
    ) -> list[EdgeVerdict]:
        batches.append((list(trajs), [None if q is None else np.array(q) for q in qs]))
        return many(v, trajs, qs)

    ArmEdgeValidator.validate_many = recorded  # type: ignore[method-assign]
    for seed in seeds:
        receding, _, start = pipeline(nodes)
        receding.plan(start, np.random.default_rng(seed))
    with open(path, "wb") as f:
        pickle.dump(batches, f)
    print(f"{len(batches)} batches, {sum(len(t) for t, _ in batches)} edges -> {path}")


def replay(path: str, out: str, repeats: int, profile: bool) -> None:
    with open(path, "rb") as f:
        batches: list[Batch] = pickle.load(f)
    _, ur5, _ = pipeline(2)  # the planner's arm and checks (as arm_pipeline builds them)
    validator = ArmEdgeValidator(ur5, load_arm_settings(config_path("arm.yaml")).joint_trajectory)
    validator.validate_many(*batches[0])  # compiled kernels loaded before timing
    wall = cpu = np.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        verdicts = [validator.validate_many(t, q) for t, q in batches]
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    edges = sum(len(t) for t, _ in batches)
    print(
        f"{edges} edges: {wall / edges * 1e3:.4f} ms/edge wall, {cpu / edges * 1e3:.4f} ms/edge CPU"
    )
    with open(out, "wb") as f:
        pickle.dump(
            [
                [(v.reason, None if v.q_end is None else v.q_end.tobytes()) for v in b]
                for b in verdicts
            ],
            f,
        )
    if profile:
        prof = cProfile.Profile(time.process_time)
        prof.enable()
        for t, q in batches:
            validator.validate_many(t, q)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(30)


def compare(a: str, b: str) -> None:
    with open(a, "rb") as fa, open(b, "rb") as fb:
        va, vb = pickle.load(fa), pickle.load(fb)
    flat_a, flat_b = [v for b in va for v in b], [v for b in vb for v in b]
    differ = sum(x != y for x, y in zip(flat_a, flat_b, strict=True))
    print(f"{len(flat_a)} verdicts, {differ} differ (reason or q_end bytes)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("batches")
    rec.add_argument("--nodes", type=int, default=300)
    rec.add_argument("--seeds", type=int, nargs="+", default=[0])
    rep = sub.add_parser("replay")
    rep.add_argument("batches")
    rep.add_argument("verdicts")
    rep.add_argument("--repeats", type=int, default=3)
    rep.add_argument("--profile", action="store_true")
    cmp = sub.add_parser("compare")
    cmp.add_argument("a")
    cmp.add_argument("b")
    args = parser.parse_args()
    if args.cmd == "record":
        record(args.batches, args.nodes, args.seeds)
    elif args.cmd == "replay":
        replay(args.batches, args.verdicts, args.repeats, args.profile)
    else:
        compare(args.a, args.b)


if __name__ == "__main__":
    main()
