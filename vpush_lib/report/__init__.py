"""What the book shows (the Jupyter Book and README): Plotly figures (:mod:`.plots`), episode
snapshots (:mod:`.snapshots`), notebook parameter checks (:mod:`.notebook`) and the README's
headline numbers from the result files (:mod:`.readme`, ``python -m vpush_lib.report.readme``).
Floor 7.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "html": ".plots", "show": ".plots", "learning_curve": ".plots", "LEARNING_ROWS": ".plots",
    "learning_curves": ".plots", "tsne_figure": ".plots", "fig9": ".plots", "fig10": ".plots", "fig9_models": ".plots", "trajectories": ".plots",
    "height_and_contacts": ".plots", "table_html": ".plots",
    "episode_snapshots": ".snapshots", "strategy_trials": ".snapshots",
    "check_params": ".notebook",
    "FORCE_ORDER": ".readme", "EVALUATION": ".readme", "WBC_EVAL": ".readme", "CAPTURABILITY": ".readme",
    "TABLE_II": ".readme", "CONTROLLER_DECODING": ".readme", "TABLE_II_A0_FITTED": ".readme",
    "impulses": ".readme", "headline_numbers": ".readme", "numbers_block": ".readme",
    "current_block": ".readme", "update_readme": ".readme", "compare_max_impulse": ".readme",
    "main": ".readme",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
