"""Cross-check: the project's ATE (``hops_graph.evaluation.metrics.position_rmse``, the ``head_ate_m`` /
``root_ate_m`` definition) equals evo's APE on the translation part, without alignment, RMSE.

Reference: the TUM fr2/desk motion-capture ground truth (``../shared/data/real``); estimate: a
seeded drifting copy of it (the simulator's IMU drift model on the positions, a small rotation
error on the orientations), same timestamps. Both are written with
``hops_graph.result.write_tum`` and read back by evo's own TUM reader.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hops_graph.core.geometry import make_pose, rot_z, tum_to_pose
from hops_graph.evaluation.metrics import position_rmse
from hops_graph.result import write_tum
from hops_graph.sim.config import ImuConfig
from hops_graph.sim.sensors import imu_drift

GT = Path(__file__).resolve().parents[1].parent / "shared/data/real/tum_fr2_desk/fr2_desk_groundtruth.txt"

pytestmark = pytest.mark.skipif(not GT.exists(), reason=f"real data absent: {GT}")


def _reference_and_estimate(seed: int = 0):
    rows = np.loadtxt(GT, comments="#")
    _, first = np.unique(rows[:, 0], return_index=True)   # the file repeats one timestamp: keep the first
    rows = rows[np.sort(first)]
    t, T_ref = tum_to_pose(rows)
    rng = np.random.default_rng(seed)
    psi, p_est = imu_drift(t - t[0], T_ref[:, :3, 3], rng, ImuConfig(heading_rw_deg_per_sqrt_s=1.0,
                                                                      position_rw_m_per_sqrt_s=0.1))
    T_est = make_pose(rot_z(psi) @ T_ref[:, :3, :3], p_est)
    return t, T_ref, T_est


def test_project_ate_matches_evo_ape(tmp_path):
    from evo.core import metrics, sync
    from evo.tools import file_interface

    t, T_ref, T_est = _reference_and_estimate()
    write_tum(tmp_path / "ref.tum", t, T_ref)
    write_tum(tmp_path / "est.tum", t, T_est)

    traj_ref = file_interface.read_tum_trajectory_file(str(tmp_path / "ref.tum"))
    traj_est = file_interface.read_tum_trajectory_file(str(tmp_path / "est.tum"))
    assert traj_ref.num_poses == traj_est.num_poses == len(t)
    traj_ref, traj_est = sync.associate_trajectories(traj_ref, traj_est, max_diff=1e-6)
    assert traj_ref.num_poses == len(t)            # same timestamps: every pose is matched
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((traj_ref, traj_est))
    evo_rmse = ape.get_statistic(metrics.StatisticsType.rmse)

    ours_memory = position_rmse(T_est[:, :3, 3], T_ref[:, :3, 3])
    ref_rows, est_rows = np.loadtxt(tmp_path / "ref.tum"), np.loadtxt(tmp_path / "est.tum")
    ours_files = position_rmse(est_rows[:, 1:4], ref_rows[:, 1:4])

    assert evo_rmse > 0.05                          # the perturbation is not trivial
    assert abs(ours_files - evo_rmse) < 1e-6
    assert abs(ours_memory - evo_rmse) < 1e-6


def test_evo_and_project_agree_on_zero_error(tmp_path):
    from evo.core import metrics
    from evo.tools import file_interface

    t, T_ref, _ = _reference_and_estimate()
    write_tum(tmp_path / "ref.tum", t, T_ref)
    traj = file_interface.read_tum_trajectory_file(str(tmp_path / "ref.tum"))
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((traj, traj))
    assert ape.get_statistic(metrics.StatisticsType.rmse) < 1e-12
    assert position_rmse(T_ref[:, :3, 3], T_ref[:, :3, 3]) == 0.0
