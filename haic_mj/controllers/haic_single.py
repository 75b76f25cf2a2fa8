"""HAIC for one robot on plain Python floats, for a robot's own control loop.

:class:`HAICSingle` runs the equations of :class:`haic_mj.controllers.haic.HAIC` (the
module docstring there has them, the signals and the robust options) with ``math`` on
scalars instead of batched numpy, every robust option included. It is not a scenario
component: the runner always uses the batched :class:`~haic_mj.controllers.haic.HAIC`.
"""

from __future__ import annotations

import math

from haic_mj.controllers.haic import ADAPT_CLIP, ADAPT_FLOOR, ATAN_GUARD, HAICParams


class HAICSingle:
    """One robot, plain Python floats: the same HAIC for an embedded loop.

    :class:`~haic_mj.controllers.haic.HAIC` is batched numpy, which costs tens of µs per
    call for a single robot. This class runs the identical equations with ``math`` on
    scalars (a few µs), for a robot's own control loop, every robust option included. It
    matches ``HAIC`` to rounding (the trig functions of ``math`` and numpy may differ in
    the last bit); the runner always uses ``HAIC``, so results never depend on which one a
    batch would have used. ``eps_eff`` and ``on_oT`` are the threshold and branch of the last step.
    """

    def __init__(self, params: HAICParams | None = None):
        self.params = params or HAICParams()
        self.reset(0.0, 0.0, 0.0)

    def reset(self, ox: float, oy: float, oth: float) -> None:
        """Algorithm 3 line 2 at rest: ``μ = o``, ``μ' = o'`` (= 0 with u = 0), rest zero."""
        self.mu = [ox, oy, oth]
        self.mu_p = [0.0, 0.0, 0.0]
        self.mu_pp = [0.0, 0.0, 0.0]
        self.mu_r = self.mu_r_p = 0.0
        self.v = self.w = 0.0
        self.n = 0.0
        # The σ switch and the ε adaptation (HAIC._init_switch).
        self.on_oT = True
        self.n_hist = (0.0, 0.0)
        self.n_seen = 0
        self.spread2 = 0.0
        self.eps_eff = self.params.eps

    def step(self, ox: float, oy: float, oth: float, goal_changed: bool = False):
        """One control period from the goal-frame observation; returns ``(v, ω)``."""
        p = self.params
        if goal_changed and p.reset_on_goal:
            v, w = self.v, self.w
            self.reset(ox, oy, oth)
            c0 = math.cos(oth)
            self.mu_p = [c0 * v, math.sin(oth) * v, w]
            self.v, self.w = v, w
        T, k, ku, kr = p.T, p.kappa_mu, p.kappa_u, p.kappa_r
        po, pop, pm, pmp = p.pi_o, p.pi_o_p, p.pi_mu, p.pi_mu_p
        mu, mu_p, mu_pp = self.mu, self.mu_p, self.mu_pp
        c, s = math.cos(oth), math.sin(oth)
        v, w = self.v, self.w
        o = (ox, oy, oth)
        o_p = (c * v, s * v, w)
        ref = (0.0, 0.0, self.mu_r)
        new_mu, new_mu_p, new_mu_pp = [0.0] * 3, [0.0] * 3, [0.0] * 3
        for i in range(3):
            e_o = o[i] - mu[i]
            e_op = o_p[i] - mu_p[i]
            e_mu = mu_p[i] + mu[i] - ref[i]
            e_mup = mu_pp[i] + mu_p[i]
            new_mu[i] = mu[i] + T * (mu_p[i] + k * (po[i] * e_o - pm[i] * e_mu))
            new_mu_p[i] = mu_p[i] + T * (
                mu_pp[i] + k * (pop[i] * e_op - pm[i] * e_mu - pmp[i] * e_mup)
            )
            new_mu_pp[i] = mu_pp[i] + T * (-k * (pmp[i] * e_mup))
        dv = -ku * (c * pop[0] * (c * v - mu_p[0]) + s * pop[1] * (s * v - mu_p[1]))
        dw = -ku * pop[2] * (w - mu_p[2])
        self.v, self.w = v + T * dv, w + T * dw
        self.mu, self.mu_p, self.mu_pp = new_mu, new_mu_p, new_mu_pp
        o_T = math.atan(new_mu_p[1] / (new_mu_p[0] + ATAN_GUARD))
        self.n = n = math.hypot(new_mu_p[0], new_mu_p[1])
        if p.continuous_o_T:  # continuous_branch
            other = o_T - math.copysign(math.pi, o_T)
            if abs(other) <= 0.5 * math.pi + p.o_T_margin and abs(other - self.mu_r) < abs(
                o_T - self.mu_r
            ):
                o_T = other
        # HAIC._switch
        spread = math.sqrt(self.spread2)
        eps_eff = p.eps + p.eps_adapt * spread if p.eps_adapt else p.eps
        self.eps_eff = eps_eff if self.on_oT else p.hysteresis * eps_eff
        on_oT = n >= self.eps_eff
        if p.eps_adapt:
            n1, n2 = self.n_hist
            cap = ADAPT_CLIP * spread + ADAPT_FLOOR * p.eps / p.eps_adapt
            d2 = min(abs(n - 2.0 * n1 + n2), cap)
            if not self.on_oT and not on_oT and self.n_seen >= 2:
                self.spread2 += p.T / p.eps_adapt_tau * (d2 * d2 - self.spread2)
            self.n_hist = (n, n1)
            self.n_seen += 1
        if p.clear_rate_on_switch and on_oT and not self.on_oT:
            self.mu_r_p = 0.0
        self.on_oT = on_oT
        pi_oT = 1.0 if on_oT else 0.0
        pi_r = 1.0 - pi_oT
        e_T, e_r = o_T - self.mu_r, self.mu_r + self.mu_r_p
        self.mu_r, self.mu_r_p = (
            self.mu_r + T * (self.mu_r_p - kr * (-pi_oT * e_T + pi_r * e_r)),
            self.mu_r_p + T * (-kr * (pi_r * e_r)),
        )
        return self.v, self.w
