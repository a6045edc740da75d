"""Studies and documented negatives built on the decoder (floor 6, above :mod:`vpush_lib.decoding`):

* :mod:`.a0_fitted`: the old fit of Table II (t_f fitted to the held-out trial's own data), kept as
  the documented negative behind ``table_ii_a0_fitted.json``, never the decoder;
* :mod:`.sensitivity`: one choice of the decoder changed at a time (``sensitivity.json``);
* :mod:`.known_law`: rung (c), the engineered controller with a known ``t_f`` law, scored against it;
* :mod:`.spread`: the headline numbers of one decoding and their spread over trial collections.

The package exports no names: each study is imported by its module.
"""

__all__ = []  # each study is imported by its module
