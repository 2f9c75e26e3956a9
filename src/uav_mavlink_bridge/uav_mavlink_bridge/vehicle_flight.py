"""The flight of the vehicle model (``vehicle_sim``): a multicopter point mass flown by a
cascaded controller shaped like the firmware's, in a steady wind with gusts, with a GNSS error
on what it knows (and reports) of its position. No sockets, no MAVLink.

Controller (horizontal; ArduPilot AC_PosControl / PX4 mc_pos_control in outline, own code):
* position P (``pos_p``: PSC_POSXY_P / MPC_XY_P) through a square-root curve (the speed from
  which it can still stop with ``accel``) gives the wanted velocity, at most ``speed``
  (WPNAV_SPEED / MPC_XY_CRUISE);
* the velocity target follows it with at most ``accel`` (WPNAV_ACCEL / MPC_ACC_HOR) and its
  acceleration changes by at most ``jerk`` (PSC_JERK_XY / MPC_JERK_AUTO) per second;
* velocity PI (``vel_p``, ``vel_i``, ``imax``: PSC_VELXY_P/_I/_IMAX, MPC_XY_VEL_P_ACC /
  _I_ACC) plus the target's acceleration as feed-forward: the acceleration asked of the
  airframe, at most g tan(``tilt_max``) (ANGLE_MAX / MPC_TILTMAX_AIR). The integrator is what
  cancels a steady wind (with ``vel_i`` 0 the wind pushes the vehicle off a held point); at the
  tilt limit it only unwinds (anti-windup).
Airframe: quadratic drag on the air-relative velocity, its coefficient set so that at
``tilt_max`` the vehicle holds against ``air_max`` [m/s] of wind and no more (a stronger wind
carries it away, however the controller tries). Vertical: a plain speed / acceleration limited
approach (``climb`` [m/s], 0: ``speed``), no wind; ``descend`` (LAND): down at ``climb``
whatever the height estimate says, as the firmware's land controller flies a descent rate (a
height estimate off by the GNSS error does not hold it hovering over the ground).
Wind: ``wind`` (north, east) [m/s] at 10 m, a log profile below (roughness 0.03 m, short
grass), plus gusts (``Gusts``: a first-order random process per axis, standard deviation
``sigma`` [m/s], correlation time 3 s). GNSS (``GnssError``): a random walk of the position
estimate (first-order, standard deviation ``sigma`` [m] per horizontal axis, half that in
height, correlation time 20 s, smoothed over 5 s) that the controller flies (so the vehicle
itself is off by it, as a real one is), and a small jitter (a fifth of ``sigma``) on each
report.

Units: metres, seconds; positions (north, east, up) [m] from home.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

G = 9.80665                      # [m/s^2]
ROUGHNESS_M = 0.03               # [m] aerodynamic roughness of the ground (short grass)
WIND_REF_M = 10.0                # [m] the height the wind is given at (the WMO standard)
GUST_TAU_S = 3.0                 # [s] correlation time of the gusts
GNSS_TAU_S = 20.0                # [s] correlation time of the GNSS error
GNSS_LAG_S = 5.0                 # [s] its smoothing (the estimator's fusion)
SUBSTEP_S = 0.01                 # [s] the longest integration step


def wind_factor(up_m: float) -> float:
    """The wind at height ``up_m`` [m] over the wind at 10 m (log profile, 0 at the ground)."""
    z = max(float(up_m), ROUGHNESS_M)
    return math.log(z / ROUGHNESS_M) / math.log(WIND_REF_M / ROUGHNESS_M)


class Markov:
    """A first-order Gauss-Markov process per axis: standard deviation ``sigma``, correlation
    time ``tau`` [s]; ``step(dt)`` returns the new values."""

    def __init__(self, sigma: float, tau: float, axes: int, rng: random.Random):
        self.sigma, self.tau, self.rng = float(sigma), float(tau), rng
        self.value = [rng.gauss(0.0, self.sigma) if sigma > 0 else 0.0 for _ in range(axes)]

    def step(self, dt: float) -> list:
        if self.sigma <= 0 or dt <= 0:
            return self.value
        a = math.exp(-dt / self.tau)
        s = self.sigma * math.sqrt(1.0 - a * a)
        self.value = [a * v + s * self.rng.gauss(0.0, 1.0) for v in self.value]
        return self.value


class Gusts(Markov):
    def __init__(self, sigma: float, rng: random.Random):
        super().__init__(sigma, GUST_TAU_S, 2, rng)


class Smooth(Markov):
    """A ``Markov`` process seen through a first-order low-pass (time constant ``lag`` [s]):
    a wander without steps (the estimate of a fused GNSS fix moves smoothly), scaled back to
    the standard deviation ``sigma``."""

    def __init__(self, sigma: float, tau: float, lag: float, axes: int, rng: random.Random):
        super().__init__(sigma * math.sqrt((tau + lag) / tau), tau, axes, rng)
        self.lag = lag
        self.out = [v / math.sqrt((tau + lag) / tau) for v in self.value]

    def step(self, dt: float) -> list:
        raw = super().step(dt)
        k = min(1.0, dt / self.lag)
        self.out = [o + k * (r - o) for o, r in zip(self.out, raw)]
        return self.out


class GnssError:
    """The position estimate's error (n, e, up) [m] and the jitter of one report."""

    def __init__(self, sigma: float, rng: random.Random):
        self.sigma, self.rng = float(sigma), rng
        self.horizontal = Smooth(sigma, GNSS_TAU_S, GNSS_LAG_S, 2, rng)
        self.vertical = Smooth(0.5 * sigma, GNSS_TAU_S, GNSS_LAG_S, 1, rng)

    def step(self, dt: float) -> list:
        return [*self.horizontal.step(dt), *self.vertical.step(dt)]

    @property
    def value(self) -> list:
        return [*self.horizontal.out, *self.vertical.out]

    def jitter(self) -> list:
        s = 0.2 * self.sigma
        return [self.rng.gauss(0.0, s) if s > 0 else 0.0 for _ in range(3)]


def _norm(v) -> float:
    return math.hypot(v[0], v[1])


def _clip(v, limit: float) -> list:
    n = _norm(v)
    return [v[0] * limit / n, v[1] * limit / n] if n > limit > 0 else [v[0], v[1]]


@dataclass
class Body:
    """The vehicle: true position ``pos`` and velocity ``vel`` (ground) [m, m/s], the goal it
    flies to (None: no position control, it drifts with the air), the limits and gains above
    (module docstring), ``wind`` (north, east) [m/s], ``gust`` and ``gnss`` sigmas."""

    speed: float = 5.0
    accel: float = 2.5
    pos_p: float = 1.0
    vel_p: float = 2.0
    vel_i: float = 1.0
    imax: float = 10.0
    jerk: float = 5.0
    tilt_max_deg: float = 30.0
    air_max: float = 13.0
    climb: float = 0.0
    wind: tuple = (0.0, 0.0)
    gust: float = 0.0
    gps_noise: float = 0.0
    seed: int = 0
    pos: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    vel: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    goal: object = None
    descend: bool = False

    def __post_init__(self):
        self.rng = random.Random(self.seed)
        self.gusts = Gusts(self.gust, self.rng)
        self.gnss = GnssError(self.gps_noise, self.rng)
        self.v_cmd = [0.0, 0.0]          # the shaped velocity target [m/s]
        self.a_cmd = [0.0, 0.0]          # its acceleration [m/s^2]
        self.integ = [0.0, 0.0]          # the velocity integrator [m/s^2]

    def set_noise(self, gust: float, gps_noise: float) -> None:
        self.gust, self.gps_noise = float(gust), float(gps_noise)
        self.gusts = Gusts(self.gust, self.rng)
        self.gnss = GnssError(self.gps_noise, self.rng)

    # ------------------------------------------------------------- read back
    @property
    def estimate(self) -> list:
        """Where the vehicle believes it is (what it flies and reports) [m]."""
        return [p + e for p, e in zip(self.pos, self.gnss.value)]

    def report(self) -> list:
        """One position report: the estimate plus the report's jitter [m]."""
        return [p + j for p, j in zip(self.estimate, self.gnss.jitter())]

    def air(self) -> list:
        """The wind (north, east) [m/s] the vehicle is in now (profile and gust)."""
        f = wind_factor(self.pos[2])
        g = self.gusts.value
        return [f * (self.wind[0] + g[0]), f * (self.wind[1] + g[1])]

    def tilt_acc(self) -> float:
        """[m/s^2] the largest horizontal acceleration the tilt limit allows."""
        return G * math.tan(math.radians(self.tilt_max_deg))

    def drag_k(self) -> float:
        """[1/m] the drag coefficient: at ``tilt_max`` it balances ``air_max`` of wind."""
        return G * math.tan(math.radians(self.tilt_max_deg)) / max(self.air_max, 0.1) ** 2

    def ground_vel(self) -> list:
        return list(self.vel)

    def hold_goal(self) -> None:
        """Hold where the vehicle believes it is (a hold mode)."""
        self.goal = list(self.estimate)

    # ---------------------------------------------------------------- flight
    def step(self, dt: float, airborne: bool) -> None:
        if dt <= 0:
            return
        n = max(1, math.ceil(dt / SUBSTEP_S))
        for _ in range(n):
            self._step(dt / n, airborne)

    def _step(self, dt: float, airborne: bool) -> None:
        self.gusts.step(dt)
        self.gnss.step(dt)
        if not airborne:
            self.vel = [0.0, 0.0, 0.0]
            self.v_cmd, self.a_cmd, self.integ = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
            self.pos[2] = max(self.pos[2], 0.0)
            return
        air = self.air()
        est = self.estimate
        if self.goal is None:        # no position control: it goes with the air
            thrust = [0.0, 0.0]
            self.v_cmd, self.integ = [self.vel[0], self.vel[1]], [0.0, 0.0]
            vz_want = 0.0
        else:
            d = [self.goal[0] - est[0], self.goal[1] - est[1]]
            want = _clip([v * self._approach(_norm(d)) / max(_norm(d), 1e-9) for v in d],
                         self.speed)
            self._shape(want, dt)
            err = [c - v for c, v in zip(self.v_cmd, self.vel[:2])]
            integ = _clip([i + self.vel_i * e * dt for i, e in zip(self.integ, err)], self.imax)
            thrust = [a + self.vel_p * e + i for a, e, i in zip(self.a_cmd, err, integ)]
            # anti-windup: at the tilt limit the integrator only unwinds (as the firmware's
            # limit flags stop it), so a long saturated leg upwind does not overshoot its cell
            if _norm(thrust) <= self.tilt_acc() or _norm(integ) < _norm(self.integ):
                self.integ = integ
            else:
                thrust = [a + self.vel_p * e + i for a, e, i in zip(self.a_cmd, err, self.integ)]
            dz = self.goal[2] - est[2]
            climb = self.climb if self.climb > 0 else self.speed
            vz_want = math.copysign(min(climb, math.sqrt(2.0 * self.accel * abs(dz)),
                                        self.pos_p * abs(dz) * 2.0), dz)
            if self.descend:
                vz_want = -climb
        thrust = _clip(thrust, self.tilt_acc())
        rel = [self.vel[0] - air[0], self.vel[1] - air[1]]
        k, r = self.drag_k(), _norm(rel)
        acc = [t - k * r * v for t, v in zip(thrust, rel)]
        self.vel[0] += acc[0] * dt
        self.vel[1] += acc[1] * dt
        dvz = max(-self.accel * dt, min(self.accel * dt, vz_want - self.vel[2]))
        self.vel[2] += dvz
        self.pos[0] += self.vel[0] * dt
        self.pos[1] += self.vel[1] * dt
        self.pos[2] = max(0.0, self.pos[2] + self.vel[2] * dt)

    def _approach(self, dist: float) -> float:
        """The square-root controller: the speed [m/s] wanted ``dist`` [m] from the goal."""
        p, a = max(self.pos_p, 1e-3), self.accel
        knee = a / (p * p)
        if dist <= knee:
            return p * dist
        return math.sqrt(2.0 * a * (dist - 0.5 * knee))

    def _shape(self, want, dt: float) -> None:
        """Move the velocity target toward ``want`` within ``accel`` and ``jerk``."""
        dv = [w - c for w, c in zip(want, self.v_cmd)]
        a_want = _clip([v / max(dt, 1e-6) for v in dv], self.accel)
        # the acceleration that still stops in time at the jerk limit
        n = _norm(dv)
        a_stop = math.sqrt(2.0 * self.jerk * n) if self.jerk > 0 else self.accel
        a_want = _clip(a_want, min(self.accel, a_stop))
        if self.jerk > 0:
            da = [w - c for w, c in zip(a_want, self.a_cmd)]
            da = _clip(da, self.jerk * dt)
            self.a_cmd = [c + x for c, x in zip(self.a_cmd, da)]
        else:
            self.a_cmd = a_want
        step = [a * dt for a in self.a_cmd]
        if _norm(step) >= n:          # would overshoot the wanted velocity: land on it
            self.v_cmd = list(want)
            self.a_cmd = _clip([v / max(dt, 1e-6) for v in dv], self.accel) if n else [0.0, 0.0]
        else:
            self.v_cmd = [c + s for c, s in zip(self.v_cmd, step)]
