"""Collision-free planning (paper Eq. 2–14), one module per stage.

* :mod:`.encounters` — where the scanned nominal comes closer than the clearance, and the window spans around it;
* :mod:`.window` — one window's problem (distances along it as a function of its amplitude vector, the limit box);
* :mod:`.qp` and :mod:`.solver` — the window solver: SQP on the window minima, minimum-norm steps, band search;
* :mod:`.fallbacks` — the last resort for a window the solver fails on (sampling rescue, then shrink);
* :mod:`.layouts` — the window layouts tried in turn, and one layout's windows;
* :mod:`.limits` — joint position and velocity limit checks;
* :mod:`.certificate` — the certificate of a layout, with re-optimisation where it falls short;
* :mod:`.global_route` — the fallback route through OMPL's RRT-Connect where no local deformation clears;
* :mod:`.duration` — ``duration="min-time"``/``"min-energy"``: one plan at a reference duration, scaled (re-certified with moving obstacles);
* :mod:`.plan` — :func:`plan` and :class:`Plan`;
* :mod:`.strategy` — :class:`Strategy`, the injectable solver, rescue and layouts.
"""

from .plan import Plan, plan
from .strategy import DEFAULT_STRATEGY, Strategy

__all__ = ["DEFAULT_STRATEGY", "Plan", "Strategy", "plan"]
