"""The decoder's validation ladder (floor 5, above the decoder's core modules): trials whose answer
is known, each built by code the decoder does not share, and the decoder's recovery of it.

* :mod:`.synthetic`: closed-loop minimum-jerk trials (rung (a)) and open-loop synthetic trials;
* :mod:`.reference_trials`: receding-horizon quintic trials integrated by ``solve_ivp`` (rung (b));
* :mod:`.rival_trials`: PD, first-order and LQR-LIP trials, integrated independently;
* :mod:`.discrimination`: the discrimination rung (the MJMPC must win on its own trials and lose on
  the rivals');
* :mod:`.ladder`: the rungs and ``controller_decoding.json`` (:func:`~.ladder.write_validation`).

The core decoding modules import nothing from here; data flows from the core into the ladder.
"""

from ..._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "synthetic_trials": ".synthetic", "closed_loop_trials": ".synthetic",
    "reference_trials": ".reference_trials", "rival_trials": ".rival_trials",
    "discrimination_rung": ".discrimination",
    "write_validation": ".ladder", "law_recovery": ".ladder", "t_f_recovery": ".ladder",
    "reference_rung": ".ladder", "dcm_reconstruction_error": ".ladder",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
