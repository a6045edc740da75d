"""The simulated robot (paper Sec. II, Table I): the NASA Valkyrie model loader and its locked URDF
(:mod:`.robot`), the joint limits of Table I (:mod:`.limits`), the push definitions and
schedules (:mod:`.pushes`) and the PyBullet world the environment and the controller drive
(:mod:`.world`, :class:`~.world.ValkyrieSim`), and the soles' support polygon (:mod:`.support`). Floor 1: it imports only the top-level floor-0 modules.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "ENV_VAR": ".robot", "URDF_NAME": ".robot", "ACTUATED_JOINTS": ".robot", "NOMINAL_POSE": ".robot",
    "SOLE_OFFSET": ".robot", "SOLE_SIZE": ".robot", "FEET": ".robot", "RobotDescriptionNotFound": ".robot",
    "ValkyrieNotFoundError": ".robot", "LockedModel": ".robot", "find_valkyrie_dir": ".robot",
    "build_locked_urdf": ".robot", "merge_fixed_links": ".robot", "default_cache_dir": ".robot",
    "locked_model": ".robot", "nominal_joint_vector": ".robot", "load_pinocchio": ".robot", "read_urdf_text": ".robot",
    "JointLimit": ".limits", "table1": ".limits", "joint_type": ".limits", "actuated_limits": ".limits",
    "DIRECTIONS": ".pushes", "PUSHED_FROM": ".pushes", "PUSH_LINKS": ".pushes", "TRAINING_LINKS": ".pushes",
    "Push": ".pushes", "RandomPushSchedule": ".pushes", "in_support": ".support",
    "ValkyrieSim": ".world", "Readings": ".world", "render_rgb": ".world", "stand": ".stance",
    "nominal_com_height": ".stance", "GRAVITY": ".constants", "VALKYRIE_MASS": ".constants",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
