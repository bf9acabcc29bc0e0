"""From the raw skeleton graph to a clean lattice of straight, classified members.

``clean_lattice(raw, cloud, params)`` runs, each step switchable in
:class:`CleanParams`:

1. chains and junction clusters (:mod:`.chains`), spur and noise removal;
2. splitting chains where they bend and fitting each piece with a robust
   least-squares line on its cloud points (:mod:`.pieces`);
3. merging pieces that continue straight, also through junction clusters
   and across gaps (:mod:`.members`);
4. keeping the real members (fragments of junction clusters and duplicate
   branches dropped, fragments across a gap absorbed), joints where member
   lines meet, at the least-squares intersection of all of them, and
   straight edges from joint to joint (:mod:`.joints`);
5. classification by the tower's axis, legs and faces (:mod:`.classify`).
"""

from .clean import clean_lattice, raw_resolution
from .params import CleanParams

__all__ = ["CleanParams", "clean_lattice", "raw_resolution"]
