"""What a probabilistic handling-quality report says, and the data it says it from."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from vehicle_assets.uncertainty.levels import EVENTS
from vehicle_assets.uncertainty.propagation import PropagationResult


@dataclass
class HQReport:
    """Everything the probabilistic handling-quality report says, and the data it says it from."""

    title: str
    category: str | None
    propagation: PropagationResult
    moments: pd.DataFrame
    sobol_first: pd.DataFrame
    sobol_total: pd.DataFrame
    level_probabilities_mc: pd.DataFrame
    level_probabilities_pce: pd.DataFrame
    level_comparison: pd.DataFrame
    samples: pd.DataFrame
    excluded: dict[str, int]
    markdown: str
    surrogate_samples: int = 0
    error_model: str = ""
    level_probabilities_mc_uncalibrated: pd.DataFrame | None = None
    files: dict[str, Path] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    figure_pngs: dict[str, bytes] = field(default_factory=dict, repr=False)
    """Each figure's PNG once drawn (figures.figure_png: up to 1.3 s a figure at paper scale), so
    that writing the report again, as the asset does with MLflow links, does not draw it again."""

    def figure_png(self, name: str) -> bytes:
        """The PNG of figure `name`, drawn the first time it is asked for."""
        if name not in self.figure_pngs:
            from vehicle_assets.uncertainty.report.figures import figure_png

            self.figure_pngs[name] = figure_png(self.figures[name])
        return self.figure_pngs[name]

    @property
    def converged(self) -> bool:
        return self.propagation.converged

    def summary(self) -> dict[str, Any]:
        """Plain-Python digest (JSON-serialisable) for asset metadata: the propagation summary,
        P(Level 1 / <=2 / <=3) per mode by MC (with intervals) and PCE (and by MC without the
        calibrated metric error, `mc_uncalibrated`, when one was added), the error model the
        Levels were rated with, and the file paths."""
        mc, pce = self.level_probabilities_mc, self.level_probabilities_pce
        before = self.level_probabilities_mc_uncalibrated
        levels = {}
        for mode in mc.index:
            levels[mode] = {
                col: {
                    "mc": float(mc.loc[mode, col]),
                    "mc_low": float(mc.loc[mode, f"{col}_low"]),
                    "mc_high": float(mc.loc[mode, f"{col}_high"]),
                    "pce": float(pce.loc[mode, col]),
                }
                for col, _ in EVENTS
            }
            if before is not None and mode in before.index:
                for col, _ in EVENTS:
                    levels[mode][col]["mc_uncalibrated"] = float(before.loc[mode, col])
            levels[mode]["n"] = int(mc.loc[mode, "n"])
            levels[mode]["n_excluded"] = int(mc.loc[mode, "n_excluded"])
        return {
            "title": self.title,
            "category": self.category,
            "error_model": self.error_model,
            "propagation": self.propagation.summary(),
            "levels": levels,
            "files": {k: str(v) for k, v in self.files.items()},
        }
