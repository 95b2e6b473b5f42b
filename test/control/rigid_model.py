"""The rigid nominal arm integrated by classical RK4, for the Lyapunov tests of the laws:
mu applied straight to the model of (1), no cables, no drives (an independent integrator,
not the plant's)."""


def rk4_step(robot, q, dq, mu, h):
    """One RK4 step of q'' = forward_dynamics(q, q', mu) over h."""
    def f(q_, dq_):
        return dq_, robot.forward_dynamics(q_, dq_, mu)
    k1 = f(q, dq)
    k2 = f(q + 0.5 * h * k1[0], dq + 0.5 * h * k1[1])
    k3 = f(q + 0.5 * h * k2[0], dq + 0.5 * h * k2[1])
    k4 = f(q + h * k3[0], dq + h * k3[1])
    return (q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            dq + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))
