"""Physical constants of the study, each defined once (SI units).

* :data:`GRAVITY`: standard gravity's magnitude, 9.81 m/s^2 (PyBullet's ground plane is set to
  ``-GRAVITY`` along z; the inverted pendulum's ``omega = sqrt(GRAVITY / z)``).
* :data:`VALKYRIE_MASS`: the mass of NASA's Valkyrie description (kg), the sum of the source URDF's
  ``<mass>`` elements (``tests/sim/test_robot.py`` reads it from the URDF); the paper quotes 129 kg
  for the real robot (Sec. II).

Floor 1 (:mod:`vpush_lib.sim`); no imports, so any floor reads it without loading PyBullet.
"""

__all__ = ["GRAVITY", "VALKYRIE_MASS"]

GRAVITY = 9.81  # m/s^2
VALKYRIE_MASS = 135.8995945  # kg, the sum of the URDF's <mass> elements (tests/sim/test_robot.py reads it)
