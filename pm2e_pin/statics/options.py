"""The options of an analysis, as one frozen, keyword-only object (:class:`AnalysisOptions`).

What the stiffness stage is asked to compute, besides the mechanism and its pose: the loading
term's variant (Eq. 2.43), the moment arm of the thesis's rule (Sect. 4.2.3), the structural
compliance (Eqs. 2.36-2.39) and the beams' torsion rule, the frame of the results (Eq. 6.26), the
loads and who holds the pose against them. Built once (by the command line from its one
declaration, :func:`pm2e_pin.cli.common.analysis_options`; by Python from keywords) and checked
when it is built, then handed whole to every stage that analyses: one pose
(:func:`pm2e_pin.statics.cartesian.stiffness`), a map's chunks (picklable, for Dask), sweeps,
designs and sensitivities.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import StiffnessError
from .frames import check_frame
from .loading import check_options
from .loads import NO_LOADS, Loads, check_hold


@dataclass(frozen=True, kw_only=True)
class AnalysisOptions:
    """How K is computed; each option is checked when the object is built (a :class:`StiffnessError`).

    ``loading``: the loading term of Eq. 2.43, ``thesis`` (the thesis's rule), ``exact`` (the
    consistent derivative, the elastic model) or ``none`` (Eq. 2.59); ``moment_arm``: ``ee``, or
    ``base`` for the spring moment arm from the chain's base point (Griffis-Duffy, Sect. 4.2.3,
    with ``thesis`` only); ``structural``: the structural compliance of links and flexures
    (Eqs. 2.36-2.39; off: zero stiffness in the constrained directions, Eq. 3.18); ``torsion``:
    None (each beam's own rule), ``polar`` (Eq. 3.12 as printed) or ``saint-venant``; ``frame``:
    the frame K and the wrenches are expressed in (Eq. 6.26: ``ee``, ``measurement``, ``world``);
    ``loads``: a :class:`~pm2e_pin.statics.loads.Loads` (None: no loads); ``hold``: who holds the
    pose against the loads, ``actuators`` or ``fixture`` (:data:`~pm2e_pin.statics.loads.HOLDS`).
    The loads are checked against a mechanism when it is analysed
    (:func:`~pm2e_pin.statics.loads.check_loads`).
    """

    loading: str = "thesis"
    moment_arm: str = "ee"
    structural: bool = True
    torsion: str | None = None
    frame: str = "ee"
    loads: Loads | None = None
    hold: str = "actuators"

    def __post_init__(self):
        check_options(self.loading, self.moment_arm, self.torsion)
        check_frame(self.frame)
        check_hold(self.hold)
        if not isinstance(self.structural, (bool, np.bool_)):
            raise StiffnessError(None, "structural", f"{self.structural!r} is not True or False")
        object.__setattr__(self, "structural", bool(self.structural))
        if self.loads is None:
            object.__setattr__(self, "loads", NO_LOADS)
        elif not isinstance(self.loads, Loads):
            raise StiffnessError(None, "loads", f"a {type(self.loads).__name__} is not a Loads "
                                 "(pm2e_pin.Loads(wrenches=..., gravity=..., torques=...))")

    def replace(self, **changes) -> AnalysisOptions:
        """These options with ``changes`` (checked as when built)."""
        return replace(self, **changes)


#: the options of an analysis asked nothing: ``thesis``, structural compliance, the ``ee`` frame, no loads
DEFAULT_OPTIONS = AnalysisOptions()
#: the same without structural compliance (rigid links, Eq. 3.18)
RIGID_OPTIONS = AnalysisOptions(structural=False)


def options_or_keywords(options: AnalysisOptions | str | None = None, **keywords) -> AnalysisOptions:
    """The options of an entry point that takes ``options`` or, as a shorthand, the options as
    keywords (``loading="exact", loads=...``: an :class:`AnalysisOptions` built from them); a string
    for ``options`` is the loading variant (``stiffness(mech, cfg, "exact")``). Both at once: a
    TypeError."""
    if isinstance(options, str):
        if "loading" in keywords:
            raise TypeError(f"the loading is given twice: '{options}' and loading={keywords['loading']!r}")
        return AnalysisOptions(loading=options, **keywords)
    if options is None:
        return AnalysisOptions(**keywords)
    if not isinstance(options, AnalysisOptions):
        raise TypeError(f"options: an AnalysisOptions, not a {type(options).__name__}")
    if keywords:
        raise TypeError(f"give the analysis options either as options=AnalysisOptions(...) or as keywords "
                        f"({', '.join(sorted(keywords))}), not both")
    return options
