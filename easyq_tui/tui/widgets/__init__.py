"""Display-only widgets of the interactive session; they render what they are given."""

from easyq_tui.tui.widgets.belief import BeliefPanel
from easyq_tui.tui.widgets.feature_table import FeatureTable
from easyq_tui.tui.widgets.history import InfoHistory
from easyq_tui.tui.widgets.stopping import StoppingPanel

__all__ = ["BeliefPanel", "FeatureTable", "InfoHistory", "StoppingPanel"]
