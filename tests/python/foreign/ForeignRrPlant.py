"""An RR plant made by another exporter (pythonfmu), for tests/python/test_ssp_packages.py.

It declares the variables of robofmu's `rr_plant` under the same names (inputs `tau[i]`,
outputs `q[i]`, `qd[i]`, `ee_pos[1..3]`, the same parameters), so that it can replace
`resources/rr_plant.fmu` in an `.ssp` without touching the SSD. Its physics is written
independently of robofmu's: the closed-form two-link equations of docs/conventions.md
(thesis eq. 3.23-3.25, corrected) with viscous friction and the constant or sinusoidal
disturbance, integrated with classical RK4 over ceil(h / internal_step) equal sub-steps,
the input held over the step, clamped to `torque_limit[i]` where that is > 0. It models the
nominal arm only: a perturbation (`uncertainty` > 0), a payload, Coulomb friction, the
rated-torque preset or measurement noise is refused at initialization (fmi2Error), never
silently ignored.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

# Thesis tables 5.1, 5.2 as docs/conventions.md settles them.
L1, L2 = 0.3, 0.15
M1, M2 = 7.848, 4.49
LC1, LC2 = 0.1554, 0.0411
I1, I2 = 0.176, 0.0411
GRAVITY = 9.81


def acceleration(q, qd, effort, friction):
    """q'' of D(q) q'' + C(q, q') q' + F q' + g(q) = effort."""
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    d11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I1 + I2
    d12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    d22 = M2 * LC2**2 + I2
    h = -M2 * L1 * LC2 * s2
    coriolis = (h * qd[1] * qd[0] + h * (qd[0] + qd[1]) * qd[1], -h * qd[0] * qd[0])
    c12 = math.cos(q[0] + q[1])
    gravity = ((M1 * LC1 + M2 * L1) * GRAVITY * math.cos(q[0]) + M2 * LC2 * GRAVITY * c12, M2 * LC2 * GRAVITY * c12)
    rhs = [effort[i] - coriolis[i] - friction[i] * qd[i] - gravity[i] for i in range(2)]
    det = d11 * d22 - d12 * d12
    return ((d22 * rhs[0] - d12 * rhs[1]) / det, (d11 * rhs[1] - d12 * rhs[0]) / det)


class ForeignRrPlant(Fmi2Slave):
    author = "robofmu tests (a foreign exporter's plant)"
    description = "RR planar arm, closed-form nominal dynamics, RK4 (pythonfmu)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.tau = [0.0, 0.0]
        self.q = [0.0, 0.0]
        self.qd = [0.0, 0.0]
        self.q0 = [0.0, 0.0]
        self.qd0 = [0.0, 0.0]
        self.friction = [0.0, 0.0]
        self.coulomb_friction = [0.0, 0.0]
        self.d_amplitude = [0.0, 0.0]
        self.d_omega = [0.0, 0.0]
        self.d_phase = [0.0, 0.0]
        self.internal_step = 1e-3
        self.uncertainty = 0.0
        self.seed = 0
        self.payload_mass = 0.0
        self.disturbance_kind = 0
        self.torque_limit = [0.0, 0.0]
        self.torque_limit_preset = 0
        self.noise_q_std = [0.0, 0.0]
        self.noise_qd_std = [0.0, 0.0]
        self.noise_seed = 0

        def vector(name, store, causality, variability=None):
            for i in range(2):
                self.register_variable(
                    Real(
                        f"{name}[{i + 1}]",
                        causality=causality,
                        variability=variability,
                        getter=lambda i=i: store[i],
                        setter=lambda v, i=i: store.__setitem__(i, v),
                    )
                )

        fixed = Fmi2Variability.fixed
        parameter = Fmi2Causality.parameter
        vector("tau", self.tau, Fmi2Causality.input)
        vector("q", self.q, Fmi2Causality.output)
        vector("qd", self.qd, Fmi2Causality.output)
        for k in range(3):
            self.register_variable(
                Real(f"ee_pos[{k + 1}]", causality=Fmi2Causality.output, getter=lambda k=k: self.end_effector()[k])
            )
        vector("q0", self.q0, parameter, fixed)
        vector("qd0", self.qd0, parameter, fixed)
        for name in ("internal_step", "uncertainty", "payload_mass"):
            self.register_variable(Real(name, causality=parameter, variability=fixed))
        self.register_variable(Integer("seed", causality=parameter, variability=fixed))
        vector("friction", self.friction, parameter, fixed)
        vector("coulomb_friction", self.coulomb_friction, parameter, fixed)
        self.register_variable(Integer("disturbance_kind", causality=parameter, variability=fixed))
        vector("disturbance_amplitude", self.d_amplitude, parameter, fixed)
        vector("disturbance_omega", self.d_omega, parameter, fixed)
        vector("disturbance_phase", self.d_phase, parameter, fixed)
        vector("torque_limit", self.torque_limit, parameter, fixed)
        self.register_variable(Integer("torque_limit_preset", causality=parameter, variability=fixed))
        vector("noise_q_std", self.noise_q_std, parameter, fixed)
        vector("noise_qd_std", self.noise_qd_std, parameter, fixed)
        self.register_variable(Integer("noise_seed", causality=parameter, variability=fixed))

    def end_effector(self):
        a, b = self.q[0], self.q[0] + self.q[1]
        return (L1 * math.cos(a) + L2 * math.cos(b), L1 * math.sin(a) + L2 * math.sin(b), 0.0)

    def exit_initialization_mode(self):
        if self.uncertainty != 0.0 or self.payload_mass != 0.0:
            raise ValueError("ForeignRrPlant models the nominal arm only: uncertainty and payload_mass must be 0")
        if self.disturbance_kind not in (0, 1, 2):
            raise ValueError("disturbance_kind must be 0, 1 or 2")
        if self.torque_limit_preset != 0 or any(s != 0.0 for s in self.noise_q_std + self.noise_qd_std):
            raise ValueError("ForeignRrPlant has no rated-torque preset and no measurement noise")
        if any(c != 0.0 for c in self.coulomb_friction):
            raise ValueError("ForeignRrPlant has no Coulomb friction: coulomb_friction must be 0")
        if not all(limit >= 0.0 for limit in self.torque_limit):
            raise ValueError("torque_limit must be >= 0")
        if not self.internal_step > 0.0:
            raise ValueError("internal_step must be positive")
        self.q[:] = self.q0
        self.qd[:] = self.qd0

    def disturbance(self, t):
        if self.disturbance_kind == 1:
            return self.d_amplitude
        if self.disturbance_kind == 2:
            return [self.d_amplitude[i] * math.sin(self.d_omega[i] * t + self.d_phase[i]) for i in range(2)]
        return (0.0, 0.0)

    def derivative(self, t, q, qd):
        d = self.disturbance(t)
        tau = [min(max(t, -limit), limit) if limit > 0.0 else t for t, limit in zip(self.tau, self.torque_limit)]
        effort = (tau[0] + d[0], tau[1] + d[1])
        return qd, acceleration(q, qd, effort, self.friction)

    def do_step(self, current_time, step_size):
        substeps = max(1, math.ceil(step_size / self.internal_step))
        dt = step_size / substeps
        q, qd = list(self.q), list(self.qd)
        for k in range(substeps):
            t = current_time + k * dt
            k1q, k1v = self.derivative(t, q, qd)
            k2q, k2v = self.derivative(t + dt / 2, [q[i] + dt / 2 * k1q[i] for i in range(2)], [qd[i] + dt / 2 * k1v[i] for i in range(2)])
            k3q, k3v = self.derivative(t + dt / 2, [q[i] + dt / 2 * k2q[i] for i in range(2)], [qd[i] + dt / 2 * k2v[i] for i in range(2)])
            k4q, k4v = self.derivative(t + dt, [q[i] + dt * k3q[i] for i in range(2)], [qd[i] + dt * k3v[i] for i in range(2)])
            q = [q[i] + dt / 6 * (k1q[i] + 2 * k2q[i] + 2 * k3q[i] + k4q[i]) for i in range(2)]
            qd = [qd[i] + dt / 6 * (k1v[i] + 2 * k2v[i] + 2 * k3v[i] + k4v[i]) for i in range(2)]
        if not all(math.isfinite(v) for v in q + qd):
            return False
        self.q[:] = q
        self.qd[:] = qd
        return True
