"""The structural standard's tolerances that the inspection marks each level against.

ANSI/TIA-222 (Structural Standard for Antenna Supporting Structures and
Antennas), section "Plans, assembly tolerances and marking" (6.1.2 in
revision F, section 13 in revisions G and H):

* **Plumb**: "the horizontal distance between the vertical centerlines at
  any two elevations shall not exceed 0.25 percent of the vertical distance
  between the two elevations" -- H/400 (quoted from TIA/EIA-222-F 6.1.2.1 in
  the TowerTalk mailing list, September 2000:
  http://lists.contesting.com/pipermail/towertalk/2000-September/033646.html;
  older revision D allowed 1 in 250 for self-supporting towers).
* **Twist**: the twist between any two elevations shall not exceed 0.5
  degree in 10 ft (3.048 m), and 5 degrees over the structure's height
  (TIA-222 6.1.2.3 / 13.2 as commonly quoted; not found in a public
  reference while writing this module: check it against your copy of the
  standard, and set :class:`Limits` to the figures you work to).

The tolerances are assembly tolerances ("readily obtainable using ordinary
installation methods"); TIA's interpretation notes that mis-alignments beyond
them must be accounted for in the structure's analysis model, not that the
structure fails.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..errors import ParameterError

FOOT_M = 0.3048

STANDARD = "ANSI/TIA-222 (assembly tolerances: rev. F 6.1.2, rev. G/H section 13)"
PLUMB_SOURCE = ("TIA/EIA-222-F 6.1.2.1 as quoted at "
                "http://lists.contesting.com/pipermail/towertalk/2000-September/033646.html")
TWIST_SOURCE = "TIA-222 twist tolerance as commonly quoted (not verified against a public copy: check your edition)"


@dataclass(frozen=True)
class Limits:
    """Plumb: offset <= height / ``plumb_ratio``; twist: <= ``twist_deg_per_10ft`` per 10 ft of height
    between any two levels and <= ``twist_total_deg`` overall."""

    plumb_ratio: float = 400.0
    twist_deg_per_10ft: float = 0.5
    twist_total_deg: float = 5.0

    def __post_init__(self):
        for name, top in (("plumb_ratio", 1e6), ("twist_deg_per_10ft", 180.0), ("twist_total_deg", 180.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 < v <= top):  # also NaN and inf
                raise ParameterError(f"{name} must be a positive number up to {top:g}, got {v!r}")

    def plumb_limit(self, height_m: float) -> float:
        """The largest offset allowed between two elevations ``height_m`` apart (m)."""
        return abs(height_m) / self.plumb_ratio

    def twist_limit(self, height_m: float) -> float:
        """The largest twist allowed between two elevations ``height_m`` apart (degrees)."""
        return min(self.twist_deg_per_10ft * abs(height_m) / (10 * FOOT_M), self.twist_total_deg)

    def as_dict(self) -> dict:
        return {**asdict(self), "standard": STANDARD, "plumb_source": PLUMB_SOURCE, "twist_source": TWIST_SOURCE,
                "plumb_text": f"H/{self.plumb_ratio:g} ({100 / self.plumb_ratio:.3g} % of the height between two levels)",
                "twist_text": f"{self.twist_deg_per_10ft:g} degree per 10 ft (3.048 m) between two levels, "
                              f"{self.twist_total_deg:g} degrees overall"}
