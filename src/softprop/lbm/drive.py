r"""The body-force drive of the lattice channel flow u~(t).

The coupled particle + fluid step is :class:`softprop.engines.lbm.LatticeEngine`.

Driving (:class:`Drive`): ``force`` applies f = 2 eta u~(t) / w^2, the force density whose steady plane
Poiseuille flow has centre-line velocity u~ (the fluid follows a switch on the viscous time
4 w^2 / (pi^2 nu), 1343 steps for 2w = 47, against T1 = 2e5 in the paper); ``pi`` adds a PI correction on the
measured cross-section mean velocity so that it tracks (2/3) u~(t) (sharper switches, and it compensates the
particle's drag). In a duct (the channel's ``walls = "yz"``) the same from its steady profile
(:class:`softprop.flows.domain.Domain`): f = eta u~ / (eta u_c / f) from the series' centre-line velocity, the
mean tracked at the duct's mean/centre ratio, the integral time its slowest mode's 1 / (nu pi^2 (1/H^2 + 1/W^2)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


from softprop.errors import ParameterError
from softprop.lbm.channel import WALLS, Channel


@dataclass
class Drive:
    """Body-force driver of u~(t).

    kind : 'force' (feed-forward 2 eta u~ / w^2) or 'pi' (plus PI control of the mean velocity)
    """

    kind: str = "force"
    kp: float = 2.0
    ki_steps: float = 0.0  # integral time in steps (0: the slowest viscous mode time)

    def __post_init__(self):
        if self.kind not in ("force", "pi"):
            raise ParameterError("drive", f"must be 'force' or 'pi', got {self.kind!r}")
        #: running sum of the mean-velocity error (PI); saved in the run state so that a resume is exact
        self.integral = 0.0
        self._duct = None

    def force(self, channel: Channel, target_centre: float) -> float:
        """The body-force density of this step for the centre-line velocity ``target_centre`` (lattice units)."""
        cfg = channel.cfg
        if cfg.walls == WALLS[0]:
            # the slit's closed forms (the run's arithmetic, bit for bit, as before the duct)
            base = 2.0 * cfg.eta * target_centre / cfg.w**2
            if self.kind == "force":
                return base
            err = (2.0 / 3.0) * target_centre - float(channel.velocity[..., 0].mean())
            Ti = self.ki_steps or 4 * cfg.w**2 / (math.pi**2 * cfg.nu)
            self.integral += err
            return base + 2.0 * cfg.eta / cfg.w**2 * 1.5 * (self.kp * err + self.integral / Ti)
        if self._duct is None or self._duct[0] != cfg:
            # (force per centre-line velocity, mean/centre ratio, slowest time) of the duct, summed once
            d = cfg.domain
            self._duct = (cfg, cfg.eta / d.centre_shape(), d.mean_over_centre(), 1.0 / d.slowest_rate(cfg.nu))
        _, per_centre, ratio, slowest = self._duct
        base = per_centre * target_centre
        if self.kind == "force":
            return base
        err = ratio * target_centre - float(channel.velocity[..., 0].mean())
        Ti = self.ki_steps or slowest
        self.integral += err
        return base + per_centre / ratio * (self.kp * err + self.integral / Ti)
