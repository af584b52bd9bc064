"""The paper's three simulation studies: what each compares, its figures, and the paper's numbers.

* ``adaptive-vs-position`` (§Evaluation of proposed adaptive trace method): greedy planner, adaptive
  trace vs position trace, 600 s; Figs. robot_pose_error_bounds and bias_error_bounds.
* ``rrt-vs-greedy`` (§RRT* optimal path vs greedy planning): both adaptive, 390 s; Fig.
  rrt_vs_greedy_bias_error.
* ``gp-vs-minsnap`` (§GP regression trajectories vs minimal snap trajectory): same waypoints, the
  same peak acceleration, 300 s; Table 1 and Fig. acc_3_axes_comparison; with the paper's
  block-form GP (``gp_block``) as a third method.
* ``arm`` (§Hardware experiment, in simulation): the UR5 with a camera, adaptive trace + GP against
  position trace + min snap (and the two mixed ones), 58 segments; Fig. localization_trace.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["STUDIES", "PairedTest", "PaperNumber", "StudyDefinition"]


@dataclass(frozen=True)
class PaperNumber:
    """A number the paper reports, and the ``summary.json`` metric we compare it with.

    Attributes:
        method: the method it belongs to.
        metric: the key in ``summary.json``'s method entry.
        value: the paper's value.
        label: what it is, with its unit.
    """

    method: str
    metric: str
    value: float
    label: str


@dataclass(frozen=True)
class PairedTest:
    """A paired Wilcoxon signed-rank test of method ``a`` against ``b`` on a per-run list.

    Attributes:
        a: first method.
        b: second method.
        per_run_key: the per-run list in ``summary.json`` (run i of ``a`` against run i of ``b``).
        label: what is compared, with its unit.
    """

    a: str
    b: str
    per_run_key: str
    label: str


@dataclass(frozen=True)
class StudyDefinition:
    """One study.

    Attributes:
        name: the ``imu-ipp experiment`` name.
        title: the paper section it reproduces.
        paper: the paper's numbers.
        tests: the paired tests of the table.
        figures: the PNGs written (names of :mod:`.plots` figures).
    """

    name: str
    title: str
    paper: tuple[PaperNumber, ...]
    tests: tuple[PairedTest, ...]
    figures: tuple[str, ...]


STUDIES = {
    "adaptive-vs-position": StudyDefinition(
        name="adaptive-vs-position",
        title="Adaptive trace vs position trace (greedy planner, paper §Results A)",
        paper=(
            PaperNumber(
                "adaptive", "final_position_rmse_m", 9.846, "localization error at the end [m]"
            ),
            PaperNumber(
                "position_trace",
                "final_position_rmse_m",
                28.04,
                "localization error at the end [m]",
            ),
        ),
        tests=(
            PairedTest(
                "adaptive",
                "position_trace",
                "per_run_final_position_error_m",
                "final localization error [m]",
            ),
            PairedTest(
                "adaptive",
                "position_trace",
                "per_run_final_accel_bias_error",
                "final accelerometer bias error [m/s^2]",
            ),
        ),
        figures=("localization_error", "bias_error", "nees"),
    ),
    "rrt-vs-greedy": StudyDefinition(
        name="rrt-vs-greedy",
        title="RRT* vs greedy, both adaptive (paper §Results B)",
        paper=(
            PaperNumber(
                "rrt_star", "final_accel_bias_rmse", 0.026, "bias error at the end [m/s^2]"
            ),
            PaperNumber("greedy", "final_accel_bias_rmse", 0.062, "bias error at the end [m/s^2]"),
        ),
        tests=(
            PairedTest(
                "rrt_star",
                "greedy",
                "per_run_final_accel_bias_error",
                "final accelerometer bias error [m/s^2]",
            ),
            PairedTest(
                "rrt_star",
                "greedy",
                "per_run_final_position_error_m",
                "final localization error [m]",
            ),
        ),
        figures=("bias_error", "localization_error", "nees"),
    ),
    "gp-vs-minsnap": StudyDefinition(
        name="gp-vs-minsnap",
        title="GP regression vs minimum snap (and the block-form GP), same waypoints "
        "(paper §Results C, Table 1)",
        paper=(
            PaperNumber("gp", "mean_accel_bias_rmse", 0.033, "average bias RMSE [m/s^2]"),
            PaperNumber("gp", "mean_position_rmse_m", 2.623, "average localization RMSE [m]"),
            PaperNumber("minsnap", "mean_accel_bias_rmse", 0.0468, "average bias RMSE [m/s^2]"),
            PaperNumber("minsnap", "mean_position_rmse_m", 5.3913, "average localization RMSE [m]"),
        ),
        tests=(
            PairedTest(
                "gp",
                "minsnap",
                "per_run_rms_accel_bias_error",
                "per-run RMS accelerometer bias error [m/s^2]",
            ),
            PairedTest(
                "gp",
                "minsnap",
                "per_run_rms_position_error_m",
                "per-run RMS localization error [m]",
            ),
            PairedTest(
                "gp_block",
                "minsnap",
                "per_run_rms_accel_bias_error",
                "per-run RMS accelerometer bias error [m/s^2]",
            ),
            PairedTest(
                "gp_block",
                "minsnap",
                "per_run_rms_position_error_m",
                "per-run RMS localization error [m]",
            ),
        ),
        figures=("acceleration_profiles", "bias_error", "localization_error", "nees"),
    ),
    "arm": StudyDefinition(
        name="arm",
        title="The hardware experiment in simulation: UR5 + camera, adaptive trace + GP vs "
        "position trace + min snap (paper §Hardware experiment, Fig. localization_trace)",
        paper=(
            PaperNumber(
                "adaptive_gp",
                "final_position_trace",
                0.704,
                "localization trace tr(P_r) after the last segment (paper: 58; unit not stated)",
            ),
            PaperNumber(
                "position_minsnap",
                "final_position_trace",
                2.540,
                "localization trace tr(P_r) after the last segment (paper: 58; unit not stated)",
            ),
        ),
        tests=(
            PairedTest(
                "adaptive_gp",
                "position_minsnap",
                "per_run_final_position_trace",
                "final localization trace tr(P_r) [m^2]",
            ),
            PairedTest(
                "adaptive_gp",
                "position_minsnap",
                "per_run_final_position_error_m",
                "final localization error [m]",
            ),
            PairedTest(
                "adaptive_gp",
                "position_minsnap",
                "per_run_final_accel_bias_error",
                "final accelerometer bias error [m/s^2]",
            ),
            PairedTest(
                "adaptive_minsnap",
                "position_minsnap",
                "per_run_final_position_trace",
                "final tr(P_r), the cost alone (both min snap) [m^2]",
            ),
            PairedTest(
                "adaptive_gp",
                "adaptive_minsnap",
                "per_run_final_position_trace",
                "final tr(P_r), the connector alone (both adaptive) [m^2]",
            ),
        ),
        figures=("position_trace",),
    ),
}
"""Every study, by its ``imu-ipp experiment`` name."""
