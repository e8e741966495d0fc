"""Terrain: one ground track per leg (six tracks), as height profiles h(x).

Each track is a polyline of vertices (x, z) with x non-decreasing (a vertical wall
is two vertices at the same x). The same polyline is the Box2D static ground of
that leg's track (plant.py builds it through b2d.py) and the profile h(x) used for
plotting and for placing the robot, so the two can never disagree.

Kinds (all heights and lengths in metres, x in the world frame, ground z = 0):
- flat:      h = 0;
- irregular: seeded raised-cosine bumps from `start` on, scaled so that the highest
             point of the whole track is `amplitude` (overlaps add up; a run's feet meet
             less, which the plant reports as touchdown_ground_max, docs/simulator.md);
- obstacle:  a block of `height` and `length` whose rear face is at `x`;
- step:      a plateau of `height` from `x` on.
Legs of one side walk on the same ground, so the usual way to build a terrain is
Terrain.sides(left, right): L1-L3 get the left profile, R1-R3 the right one (an
irregular right side is seeded with seed + 1 so the two sides differ).
"""

from __future__ import annotations

import bisect

from dataclasses import dataclass, replace
from typing import Sequence, Union

import numpy as np

X_MIN = -2.0   # m, where every track starts
X_MAX = 30.0   # m, where every track ends (60 s at 0.3 m/s fits)


@dataclass(frozen=True)
class Flat:
    kind = "flat"


@dataclass(frozen=True)
class Irregular:
    amplitude: float = 0.01     # m, highest point of the whole profile (x_min..x_max)
    seed: int = 0
    start: float = 0.35         # m, flat before this x (where the robot stands at first)
    bumps_per_m: float = 8.0
    width_min: float = 0.04     # m, base width of one bump
    width_max: float = 0.16
    dx: float = 0.01            # m, polyline vertex spacing (Box2D cost grows with it)
    kind = "irregular"


@dataclass(frozen=True)
class Obstacle:
    x: float = 0.5              # m, rear (first met) face of the block
    height: float = 0.03
    length: float = 0.10
    kind = "obstacle"


@dataclass(frozen=True)
class Step:
    x: float = 0.5              # m, where the plateau begins
    height: float = 0.02
    kind = "step"


TrackSpec = Union[Flat, Irregular, Obstacle, Step]


def _vertices(spec: TrackSpec, x_min: float, x_max: float) -> np.ndarray:
    if isinstance(spec, Flat):
        v = [(x_min, 0.0), (x_max, 0.0)]
    elif isinstance(spec, Obstacle):
        x0, x1, h = spec.x, spec.x + spec.length, spec.height
        v = [(x_min, 0.0), (x0, 0.0), (x0, h), (x1, h), (x1, 0.0), (x_max, 0.0)]
    elif isinstance(spec, Step):
        v = [(x_min, 0.0), (spec.x, 0.0), (spec.x, spec.height), (x_max, spec.height)]
    elif isinstance(spec, Irregular):
        rng = np.random.default_rng(spec.seed)
        xs = np.arange(spec.start, x_max + spec.dx / 2, spec.dx)
        zs = np.zeros_like(xs)
        n = int(spec.bumps_per_m * (x_max - spec.start))
        centres = rng.uniform(spec.start, x_max, n)
        widths = rng.uniform(spec.width_min, spec.width_max, n)
        heights = rng.uniform(0.3, 1.0, n)
        for c, w, a in zip(centres, widths, heights):
            u = np.abs(xs - c) / (w / 2)
            inside = u < 1.0
            zs[inside] += a * 0.5 * (1.0 + np.cos(np.pi * u[inside]))
        top = zs.max() if n else 0.0
        if top > 0:
            # overlapping bumps add up: scale so the highest point is `amplitude`
            zs *= spec.amplitude / top
        zs[0] = 0.0
        v = [(x_min, 0.0)] + list(zip(xs.tolist(), zs.tolist()))
        if v[-1][0] < x_max:
            v.append((x_max, 0.0))
    else:
        raise TypeError(f"unknown track spec {spec!r}")
    return np.asarray(v, dtype=np.float64)


class Track:
    """One leg's ground: the polyline and its height profile."""

    def __init__(self, spec: TrackSpec, x_min: float = X_MIN, x_max: float = X_MAX):
        self.spec = spec
        self.vertices = _vertices(spec, x_min, x_max)
        self._x = self.vertices[:, 0]
        self._z = self.vertices[:, 1]
        self._xl = self._x.tolist()   # plain lists: scalar look-ups per tick are faster
        self._zl = self._z.tolist()

    def height(self, x):
        """h(x) in m; at a vertical wall the top counts. Outside the track: its end heights."""
        x = np.asarray(x, dtype=np.float64)
        xs, zs = self._x, self._z
        i = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 2)
        x0, x1, z0, z1 = xs[i], xs[i + 1], zs[i], zs[i + 1]
        span = np.where(x1 > x0, x1 - x0, 1.0)
        t = np.clip((x - x0) / span, 0.0, 1.0)
        h = z0 + t * (z1 - z0)
        return float(h) if h.ndim == 0 else h

    def height_at(self, x: float) -> float:
        """Scalar h(x), the same rule as height(), without numpy overhead."""
        xs, zs = self._xl, self._zl
        i = min(max(bisect.bisect_right(xs, x) - 1, 0), len(xs) - 2)
        x0, x1 = xs[i], xs[i + 1]
        if x1 <= x0:
            return zs[i + 1] if x >= x1 else zs[i]
        t = min(max((x - x0) / (x1 - x0), 0.0), 1.0)
        return zs[i] + t * (zs[i + 1] - zs[i])

    def clearance(self, xs: Sequence[float], zs: Sequence[float]) -> float:
        """Smallest height of the polyline (xs ascending, zs) over this ground, m (negative:
        inside it). Exact for the two piecewise linear profiles: the difference is smallest
        at a vertex of one of them; at a wall both its ends count (the top is the tighter)."""
        xs_l, zs_l = list(xs), list(zs)
        best = min(z - self.height_at(x) for x, z in zip(xs_l, zs_l))
        i0 = bisect.bisect_left(self._xl, xs_l[0])
        i1 = bisect.bisect_right(self._xl, xs_l[-1])
        if i1 > i0:
            vx = self._x[i0:i1]
            best = min(best, float(np.min(np.interp(vx, xs_l, zs_l) - self._z[i0:i1])))
        return best

    def max_height(self, x_lo: float, x_hi: float) -> float:
        """Highest ground between x_lo and x_hi (the vertices inside and both ends)."""
        i0 = bisect.bisect_left(self._xl, x_lo)
        i1 = bisect.bisect_right(self._xl, x_hi)
        top = max(self.height_at(x_lo), self.height_at(x_hi))
        if i1 > i0:
            top = max(top, max(self._zl[i0:i1]))
        return top


class Terrain:
    """Six tracks in leg order L1 L2 L3 R1 R2 R3."""

    def __init__(self, specs: Sequence[TrackSpec], x_min: float = X_MIN, x_max: float = X_MAX):
        if len(specs) != 6:
            raise ValueError("a terrain has six tracks (L1 L2 L3 R1 R2 R3)")
        self.specs = tuple(specs)
        cache = {}
        tracks = []
        for s in self.specs:
            if s not in cache:   # legs of one side share one profile: build once
                cache[s] = Track(s, x_min, x_max)
            tracks.append(cache[s])
        self.tracks = tuple(tracks)

    @classmethod
    def sides(cls, left: TrackSpec, right: TrackSpec | None = None, **kw) -> "Terrain":
        if right is None:
            right = replace(left, seed=left.seed + 1) if isinstance(left, Irregular) else left
        return cls([left] * 3 + [right] * 3, **kw)

    @classmethod
    def flat(cls) -> "Terrain":
        return cls.sides(Flat(), Flat())

    def height(self, leg: int, x):
        return self.tracks[leg].height(x)

    def describe(self) -> list:
        return [dict(kind=s.kind, **{k: getattr(s, k) for k in getattr(s, "__dataclass_fields__", {})})
                for s in self.specs]


TERRAIN_NAMES = ("flat", "irregular", "obstacle", "obstacle-left", "step")


def make_terrain(name: str, seed: int = 0, **params) -> Terrain:
    """A named terrain for the command line: flat, irregular (amplitude, seed),
    obstacle (both sides), obstacle-left (left side only), step. params go to the spec."""
    if name == "flat":
        return Terrain.flat()
    if name == "irregular":
        return Terrain.sides(Irregular(seed=seed, **params))
    if name == "obstacle":
        return Terrain.sides(Obstacle(**params), Obstacle(**params))
    if name == "obstacle-left":
        return Terrain.sides(Obstacle(**params), Flat())
    if name == "step":
        return Terrain.sides(Step(**params), Step(**params))
    raise ValueError(f"unknown terrain {name!r}; choose one of {', '.join(TERRAIN_NAMES)}")
