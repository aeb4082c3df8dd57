"""The uncertainty set and the draws of the runs (see :mod:`hexarot.montecarlo`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import InitVar, dataclass

import numpy as np

from ..errors import InvalidInputError
from ..geometry import DEFAULT_GEOMETRY, Geometry


def _pair(name: str, value, low: float = 0.0, integer: bool = False) -> tuple:
    """``value`` as a checked range (low, high); ``name`` is how messages call it."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} is a range (low, high), got {value!r}") from None
    for v in (lo, hi):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(v):
            raise InvalidInputError(f"{name} must be two finite numbers, got {value!r}")
        if integer and int(v) != v:
            raise InvalidInputError(f"{name} counts samples: whole numbers, got {value!r}")
    if lo < low:
        raise InvalidInputError(f"{name} = {value!r}: its low end must be >= {low:g} (a "
                                "negative range)")
    if hi < lo:
        raise InvalidInputError(f"{name} = {value!r}: high < low (a negative range)")
    return (int(lo), int(hi)) if integer else (float(lo), float(hi))


@dataclass(frozen=True)
class UncertaintySet:
    """What differs between the plant and the controller's model, and how it is drawn.

    Every quantity is drawn independently of the others, uniformly (continuous uniform on
    the stated interval; the delay: discrete uniform over the whole numbers of its range):

    * ``platform_mass`` (kg): the plant's platform mass on ``[low, high]`` (default 6-60 kg,
      the paper's range); the disc's inertia scales with it as in :class:`Geometry`.
    * ``com_offset`` (m): the centre of mass moved sideways by ``x`` and ``y`` (platform
      axes), each on ``[-a, a]`` (default +-2 cm): a square, not a disc.
    * ``platform_inertia`` (fraction): the disc's inertia about its centre of mass times
      ``s`` on ``[1 - a, 1 + a]`` (default +-30 %), the three principal moments together.
    * ``link_mass`` (fraction): each link type's mass times its own factor on
      ``[1 - a, 1 + a]`` (default +-20 %); :class:`Geometry` has one mass per link *type*,
      so the six cranks share one draw and the six rods another.
    * ``link_length`` (m): each link type's length plus its own offset on ``[-a, a]``
      (default +-1 mm), lower (crank) and upper (rod) drawn independently, shared by the six
      legs of the type (Geometry has one length per type). Plant only: the controller's
      kinematics stay nominal.
    * ``damping`` (N m s/rad): viscous friction on every joint of the plant on
      ``[low, high]`` (default 0-0.5; 0.5 N m s/rad costs ~4 N m at the circle's 8 rad/s
      peak motor rate, against the 165 N m it needs).
    * ``pose_noise`` (m and rad) and ``rate_noise`` (m/s and rad/s): the standard deviations
      of the white Gaussian sensor noise on the measured pose and rate, on ``[low, high]``
      (defaults 0-1e-5 and 0-1e-3: ~ an encoder's resolution through the kinematics, and a
      filtered rate).
    * ``delay`` (control samples): the torque computed at one sample applied ``d`` samples
      later, ``d`` uniform over ``{low, ..., high}`` (default 0 or 1).

    A range with ``high < low``, a negative low end or a fraction >= 1 is refused
    (:class:`~hexarot.errors.InvalidInputError`). ``labels`` (not a field) maps field names
    to what the messages call them (the command line passes its flags, e.g. ``--mass``);
    by default ``UncertaintySet.<field>``.
    """

    platform_mass: tuple[float, float] = (6.0, 60.0)
    com_offset: float = 0.02
    platform_inertia: float = 0.30
    link_mass: float = 0.20
    link_length: float = 1e-3
    damping: tuple[float, float] = (0.0, 0.5)
    pose_noise: tuple[float, float] = (0.0, 1e-5)
    rate_noise: tuple[float, float] = (0.0, 1e-3)
    delay: tuple[int, int] = (0, 1)
    labels: InitVar[dict[str, str] | None] = None

    def __post_init__(self, labels: dict[str, str] | None) -> None:
        put = object.__setattr__

        def label(name: str) -> str:
            return (labels or {}).get(name, f"UncertaintySet.{name}")

        lo, hi = _pair(label("platform_mass"), self.platform_mass)
        if lo <= 0:
            raise InvalidInputError(f"{label('platform_mass')} = {self.platform_mass!r}: "
                                    "masses must be > 0 kg")
        put(self, "platform_mass", (lo, hi))
        for name, limit in (("com_offset", None), ("platform_inertia", 1.0),
                            ("link_mass", 1.0), ("link_length", None)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(v) or v < 0:
                raise InvalidInputError(f"{label(name)} is a half-width >= 0, got {v!r} (a "
                                        "negative range)")
            if limit is not None and v >= limit:
                raise InvalidInputError(f"{label(name)} is a fraction < 1 (the factor 1 +- "
                                        f"{name.replace('_', ' ')} must stay > 0), got {v!r}")
            put(self, name, float(v))
        if self.link_length >= min(DEFAULT_GEOMETRY.lower_link_length,
                                   DEFAULT_GEOMETRY.upper_link_length):
            raise InvalidInputError(f"{label('link_length')} = {self.link_length!r} m is as "
                                    "long as a link")
        for name in ("damping", "pose_noise", "rate_noise"):
            put(self, name, _pair(label(name), getattr(self, name)))
        put(self, "delay", _pair(label("delay"), self.delay, integer=True))

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class RunParams:
    """One run's draw: the plant's values (absolute, SI), the sensor noise, the delay and the
    seed of the run's noise."""

    run: int
    noise_seed: int
    platform_mass: float
    com_offset_x: float
    com_offset_y: float
    platform_inertia_scale: float
    lower_link_mass: float
    upper_link_mass: float
    lower_link_length: float
    upper_link_length: float
    damping: float
    pose_noise: float
    rate_noise: float
    delay: int

    def geometry(self, nominal: Geometry = DEFAULT_GEOMETRY) -> Geometry:
        """The plant's geometry: ``nominal`` with the drawn values."""
        return nominal.replace(
            platform_mass=self.platform_mass, com_offset_x=self.com_offset_x,
            com_offset_y=self.com_offset_y, platform_inertia_scale=self.platform_inertia_scale,
            lower_link_mass=self.lower_link_mass, upper_link_mass=self.upper_link_mass,
            lower_link_length=self.lower_link_length, upper_link_length=self.upper_link_length)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


#: the drawn columns of the table, in order (``run`` first)
PARAM_COLUMNS = tuple(f.name for f in dataclasses.fields(RunParams))
#: the parameters the figures plot failures against (everything drawn but the noise seed)
DRAWN = tuple(c for c in PARAM_COLUMNS if c not in ("run", "noise_seed"))


def _seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError(f"seed must be a whole number >= 0, got {seed!r}")
    return int(seed)


def draw(uncertainty: UncertaintySet, seed: int, n: int, start: int = 0) -> list[RunParams]:
    """The draws of runs ``start .. start + n - 1``. Run ``i``'s values come from its own
    generator ``default_rng([seed, i])``, in a fixed order, so they do not depend on ``n``,
    on the other runs or on who runs them."""
    u = uncertainty
    if not isinstance(u, UncertaintySet):
        raise InvalidInputError(f"uncertainty must be an UncertaintySet, got {u!r}")
    seed = _seed(seed)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidInputError(f"the number of runs must be a whole number >= 1, got {n!r}")
    if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or start < 0:
        raise InvalidInputError(f"start must be a run index >= 0, got {start!r}")
    g = DEFAULT_GEOMETRY
    out = []
    for i in range(int(start), int(start) + int(n)):
        rng = np.random.default_rng([seed, i])
        uni = rng.uniform
        out.append(RunParams(
            run=i,
            noise_seed=int(rng.integers(0, 2**63 - 1)),
            platform_mass=float(uni(*u.platform_mass)),
            com_offset_x=float(uni(-u.com_offset, u.com_offset)),
            com_offset_y=float(uni(-u.com_offset, u.com_offset)),
            platform_inertia_scale=float(uni(1 - u.platform_inertia, 1 + u.platform_inertia)),
            lower_link_mass=float(g.lower_link_mass * uni(1 - u.link_mass, 1 + u.link_mass)),
            upper_link_mass=float(g.upper_link_mass * uni(1 - u.link_mass, 1 + u.link_mass)),
            lower_link_length=float(g.lower_link_length + uni(-u.link_length, u.link_length)),
            upper_link_length=float(g.upper_link_length + uni(-u.link_length, u.link_length)),
            damping=float(uni(*u.damping)),
            pose_noise=float(uni(*u.pose_noise)),
            rate_noise=float(uni(*u.rate_noise)),
            delay=int(rng.integers(u.delay[0], u.delay[1] + 1)),
        ))
    return out
