"""What a run reports: :mod:`.statistics` (Tables tab:jk_preset_results / tab:dp_seed_ablation
numbers), :mod:`.diagnosis` (why nothing is all-stage feasible), :mod:`.tables` (the ablation
tables as text) and :mod:`.plots` (Figs. Generation_slices and boresult; matplotlib is imported
only when drawing)."""
from .diagnosis import diagnose
from .statistics import cumulative_unique_feasible, run_statistics
from .tables import format_init_table, format_weight_table

__all__ = ["cumulative_unique_feasible", "diagnose", "format_init_table", "format_weight_table", "run_statistics"]
