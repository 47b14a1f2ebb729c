"""What asset metadata shows: matplotlib (Agg) figures as inline PNG Markdown no wider than
Dagster's metadata dialog, Markdown tables that fit it (numbers to 4 significant figures, wide
frames split into several tables), floats rounded for display, and the row count and column
schema of a stored frame."""

from __future__ import annotations

import base64
import io
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def new_figure(width_in: float = 6.0, height_in: float = 4.0) -> Figure:
    """A figure that needs no display (the Agg canvas)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), dpi=90)


MAX_IMAGE_WIDTH_PX = 860
"""The widest inline figure: Dagster's metadata dialog and MLflow's viewer show ~900 px."""
MAX_TABLE_COLUMNS = 6
"""The most value columns of one Markdown table in metadata (wider frames are split)."""


def png_bytes(figure: Figure, max_width_px: int = MAX_IMAGE_WIDTH_PX) -> bytes:
    """The figure as PNG, at its own dpi or less so that it is at most `max_width_px` wide."""
    width_in = figure.get_size_inches()[0]
    dpi = min(float(figure.dpi), 0.95 * max_width_px / width_in)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", bbox_inches="tight", dpi=dpi)
    return buffer.getvalue()


def markdown_image(figure: Figure, title: str = "") -> str:
    """The figure as Markdown with an inline PNG (at most MAX_IMAGE_WIDTH_PX wide), for
    `MetadataValue.md`."""
    encoded = base64.b64encode(png_bytes(figure)).decode("ascii")
    return (
        f"{title}\n\n![{title}](data:image/png;base64,{encoded})"
        if title
        else (f"![figure](data:image/png;base64,{encoded})")
    )


def scatter_figure(
    frame: pd.DataFrame, x: str, y: str, colour: str, title: str, xlabel: str = "", ylabel: str = ""
) -> Figure:
    """A scatter of `y` against `x` coloured by `colour`, valid cases only."""
    figure = new_figure()
    axes = figure.subplots()
    shown = frame[frame["valid"]] if "valid" in frame else frame
    points = axes.scatter(shown[x], shown[y], c=shown[colour], s=6, cmap="viridis")
    figure.colorbar(points, ax=axes, label=colour)
    axes.set_xlabel(xlabel or x)
    axes.set_ylabel(ylabel or y)
    axes.set_title(title)
    axes.grid(True, alpha=0.3)
    return figure


def significant(value: float, digits: int = 4) -> float:
    """`value` rounded to `digits` significant figures, for display (non-finite unchanged)."""
    value = float(value)
    if value == 0.0 or not math.isfinite(value):
        return value
    return round(value, digits - 1 - math.floor(math.log10(abs(value))))


def markdown_table(
    frame: pd.DataFrame, digits: int = 4, max_columns: int = MAX_TABLE_COLUMNS
) -> str:
    """A frame as Markdown, numbers to `digits` significant figures; a frame with more than
    `max_columns` columns becomes several tables of at most that many (each with the index), so
    that none is cut off at the dialog's edge."""

    def cell(value: object) -> str:
        if isinstance(value, bool | np.bool_):
            return "yes" if value else "no"
        if isinstance(value, float | np.floating):
            return "" if np.isnan(value) else f"{value:.{digits}g}"
        return str(value)

    parts = []
    for first in range(0, max(len(frame.columns), 1), max_columns):
        part = frame.iloc[:, first : first + max_columns]
        header = "| " + " | ".join([str(frame.index.name or ""), *map(str, part.columns)]) + " |"
        rule = "|" + "---|" * (len(part.columns) + 1)
        rows = [
            "| " + " | ".join([str(index), *(cell(v) for v in row)]) + " |"
            for index, row in zip(part.index, part.itertuples(index=False), strict=True)
        ]
        parts.append("\n".join([header, rule, *rows]))
    return "\n\n".join(parts)


def frame_metadata(frame: pd.DataFrame) -> dict[str, Any]:
    """Dagster's standard metadata of a stored frame: `dagster/row_count` and
    `dagster/column_schema` (each column's name and dtype)."""
    from dagster import MetadataValue, TableColumn, TableSchema

    columns = [TableColumn(name=str(name), type=str(dtype)) for name, dtype in frame.dtypes.items()]
    return {
        "dagster/row_count": MetadataValue.int(len(frame)),
        "dagster/column_schema": MetadataValue.table_schema(TableSchema(columns=columns)),
    }
