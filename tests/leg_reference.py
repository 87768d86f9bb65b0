"""Independent reference for the leg dynamics: a MuJoCo closed-chain leg evaluated with mj_inverse.

docs/mechanism.md §5: the tree coordinates (alpha, beta, theta, phi, l1) and their rates come from the
analytic kinematics; with constraints disabled, mj_inverse gives the generalised force the tree needs,
    qfrc_inverse - qfrc_external = B^T [F, M] + (J_b1 - J_tip)^T lam,
which is solved for the screw force F, the RUPU torque M and the B1 force lam (chain on platform).
"""

from __future__ import annotations

import mujoco
import numpy as np

from wheelleg.envs import mechanism as mech
from wheelleg.envs.robot.leg_model import single_leg_spec


class MujocoLeg:
    """One leg in MuJoCo with the reference solve."""

    def __init__(self, params: mech.LegParams):
        self.params = params
        spec, self.names = single_leg_spec(params)
        self.model = spec.compile()
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dof = {j: m.jnt_dofadr[m.joint(getattr(self.names, j)).id] for j in ("alpha", "beta", "theta", "phi", "l1")}
        self.qpos_adr = {j: m.jnt_qposadr[m.joint(getattr(self.names, j)).id] for j in self.dof}

    def set_state(self, alpha, beta, da, db, dda, ddb):
        k = mech.chain_kinematics(alpha, beta, da, db, dda, ddb, params=self.params)
        values = {
            "alpha": (alpha, da, dda), "beta": (beta, db, ddb),
            "theta": (k.theta, k.theta_dot, k.theta_ddot), "phi": (k.phi, k.phi_dot, k.phi_ddot),
            "l1": (k.l1, k.l1_dot, k.l1_ddot),
        }
        d = self.data
        for j, (q, v, a) in values.items():
            d.qpos[self.qpos_adr[j]] = q
            d.qvel[self.dof[j]] = v
            d.qacc[self.dof[j]] = a
        return k

    def site_pos(self, name: str) -> np.ndarray:
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.site(name).xpos.copy()

    def inverse_dynamics(self, alpha, beta, da, db, dda, ddb, gravity=None, f_ext=None, n_ext=None):
        """(F, M, lam, loop_gap) from MuJoCo for one state; loop_gap = |tip - b1| in m."""
        m, d = self.model, self.data
        m.opt.gravity[:] = self.params.gravity if gravity is None else gravity
        self.set_state(alpha, beta, da, db, dda, ddb)
        mujoco.mj_inverse(m, d)
        tau = d.qfrc_inverse.copy()
        if f_ext is not None or n_ext is not None:
            qext = np.zeros(m.nv)
            f = np.zeros(3) if f_ext is None else np.asarray(f_ext, float)
            n = np.zeros(3) if n_ext is None else np.asarray(n_ext, float)
            body = m.body(self.names.platform).id
            mujoco.mj_applyFT(m, d, f, n, d.site(self.names.p).xpos, body, qext)
            tau -= qext
        jb = np.zeros((3, m.nv))
        jt = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jb, None, m.site(self.names.b1).id)
        mujoco.mj_jacSite(m, d, jt, None, m.site(self.names.tip).id)
        A = np.zeros((m.nv, 5))
        A[self.dof["l1"], 0] = 1.0
        A[self.dof["beta"], 1] = 1.0
        A[:, 2:] = (jb - jt).T
        x = np.linalg.solve(A, tau)
        gap = np.linalg.norm(d.site(self.names.tip).xpos - d.site(self.names.b1).xpos)
        return x[0], x[1], x[2:], gap
