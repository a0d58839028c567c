"""The quadrotor body in pybullet: per-rotor thrust kf w^2 and reaction torque km w^2 applied each
step, quadratic aerodynamic drag against the relative wind, optional ground effect, and the
gimbal pitch joint driven by a rate-limited servo. Body frame FLU (x forward, y left, z up).

Rotors in X configuration, numbered 0 front-left (CCW), 1 rear-left (CW), 2 rear-right (CCW),
3 front-right (CW) seen from above; a CCW rotor's reaction torque on the body is -km w^2 about z.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.params import VehicleParams

URDF = Path(__file__).resolve().parent / "assets" / "m300.urdf"
_S = np.sqrt(0.5)
ROTOR_XY = np.array([[_S, _S], [-_S, _S], [-_S, -_S], [_S, -_S]])   # unit directions of the arms
SPIN = np.array([1.0, -1.0, 1.0, -1.0])                               # +1 CCW


def mixer_matrix(params: VehicleParams) -> np.ndarray:
    """(4, 4) map from squared rotor speeds to [thrust, tau_x, tau_y, tau_z]."""
    L, kf, km = params.arm_m, params.kf, params.km
    xy = ROTOR_XY * L
    return np.array([np.full(4, kf), kf * xy[:, 1], -kf * xy[:, 0], -km * SPIN])


class Vehicle:
    def __init__(self, world, params: VehicleParams, position: np.ndarray, heading_enu_rad: float = 0.0):
        p = world.p
        self.world, self.p, self.cid, self.params = world, p, world.cid, params
        quat = p.getQuaternionFromEuler([0, 0, heading_enu_rad])
        self.body = p.loadURDF(str(URDF), basePosition=list(position), baseOrientation=quat,
                               flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self.cid)
        p.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=self.cid)
        p.changeDynamics(self.body, 0, linearDamping=0.0, angularDamping=0.0, physicsClientId=self.cid)
        self.mix = mixer_matrix(params)
        self.mix_inv = np.linalg.inv(self.mix)
        self.w = np.full(4, params.hover_w)
        self.gimbal_q = 0.0            # joint angle = -gimbal pitch
        self.gimbal_target = 0.0
        self._gimbal_set = False
        self.mass = sum(p.getDynamicsInfo(self.body, k, physicsClientId=self.cid)[0] for k in (-1, 0))

    # -- state ----------------------------------------------------------------------------
    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, rotation world_from_body (3, 3), angular velocity in body frame)."""
        p = self.p
        pos, quat = p.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)
        vel, omega = p.getBaseVelocity(self.body, physicsClientId=self.cid)
        R = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return np.array(pos), np.array(vel), R, R.T @ np.array(omega)

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre (3,), world_from_cam (3, 3) with OpenCV axes) of the gimbal's camera."""
        st = self.p.getLinkState(self.body, 0, computeForwardKinematics=True, physicsClientId=self.cid)
        R_link = np.array(self.p.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        # link x = optical axis (forward), link y = left, link z = up  ->  cv x = -y, cv y = -z, cv z = x
        R_cv = np.stack([-R_link[:, 1], -R_link[:, 2], R_link[:, 0]], axis=1)
        return np.array(st[4]), R_cv

    # -- actuation ------------------------------------------------------------------------
    def rotor_speeds_for(self, thrust: float, torque: np.ndarray) -> np.ndarray:
        """Rotor speeds (4,) for a collective thrust (N) and body torques (3,), clipped to limits."""
        w2 = self.mix_inv @ np.r_[thrust, torque]
        return np.sqrt(np.clip(w2, self.params.w_min ** 2, self.params.w_max ** 2))

    def apply(self, w: np.ndarray, wind: np.ndarray, dt: float, state=None) -> np.ndarray:
        """Apply rotor forces/torques, drag and the gimbal servo for one step; returns rotor thrusts."""
        p, par = self.p, self.params
        self.w = np.clip(w, par.w_min, par.w_max)
        thrusts = par.kf * self.w ** 2
        pos, vel, R, _ = self.state() if state is None else state
        if par.ground_effect:
            z = max(pos[2] - self.world.meta.get("ground_z", 0.0), par.rotor_radius_m / 2)
            thrusts = thrusts / (1 - (par.rotor_radius_m / (4 * z)) ** 2)
        # the four rotor forces and reaction torques as one net force at the centre of mass and one torque
        tau_body = np.array([(thrusts * ROTOR_XY[:, 1]).sum() * par.arm_m,
                             -(thrusts * ROTOR_XY[:, 0]).sum() * par.arm_m,
                             float(-(par.km * SPIN * self.w ** 2).sum())])
        rel = vel - wind
        drag = -0.5 * par.air_density * par.drag_cda_m2 * np.linalg.norm(rel) * rel
        force = R[:, 2] * thrusts.sum() + drag
        p.applyExternalForce(self.body, -1, force.tolist(), pos.tolist(), p.WORLD_FRAME, physicsClientId=self.cid)
        p.applyExternalTorque(self.body, -1, (R @ tau_body).tolist(), p.WORLD_FRAME, physicsClientId=self.cid)
        # gimbal: rate-limited servo towards the target angle (position control of the joint)
        step = np.radians(par.gimbal_rate_dps) * dt
        q = self.gimbal_q + float(np.clip(self.gimbal_target - self.gimbal_q, -step, step))
        if q != self.gimbal_q or not self._gimbal_set:
            self.gimbal_q = q
            p.setJointMotorControl2(self.body, 0, p.POSITION_CONTROL, targetPosition=q, force=50.0,
                                    positionGain=0.5, velocityGain=1.0, physicsClientId=self.cid)
            self._gimbal_set = True
        return thrusts

    def set_gimbal_pitch(self, pitch_rad: float) -> None:
        lo, hi = np.radians(self.params.pitch_min_deg), np.radians(self.params.pitch_max_deg)
        self.gimbal_target = -float(np.clip(pitch_rad, lo, hi))

    def gimbal_pitch(self) -> float:
        q = self.p.getJointState(self.body, 0, physicsClientId=self.cid)[0]
        return -float(q)

    def contacts(self) -> list:
        return self.p.getContactPoints(bodyA=self.body, physicsClientId=self.cid)
