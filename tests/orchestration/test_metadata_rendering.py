"""What asset metadata and MLflow show, without a rebuild: stored curves downsampled with their
ends, display rounding, tables split to fit, figures no wider than the dialog, the HTML page,
and the row count and column schema of a stored frame."""

import re
import struct

import numpy as np
import pandas as pd
import pytest
from dagster import build_output_context

from vehicle_assets.orchestration.io_managers import AssetStorage
from vehicle_assets.orchestration.plots import (
    MAX_IMAGE_WIDTH_PX,
    frame_metadata,
    markdown_table,
    new_figure,
    png_bytes,
    significant,
)
from vehicle_assets.orchestration.tracked_training import CURVE_POINTS, downsampled_curve
from vehicle_assets.uncertainty.report import render_html


def _png_width(png: bytes) -> int:
    return struct.unpack(">I", png[16:20])[0]


def test_a_long_curve_keeps_at_most_200_points_with_both_ends():
    losses = np.exp(-np.arange(3000) / 400.0)
    kept = downsampled_curve(losses)
    assert len(kept) == CURVE_POINTS == 200
    assert kept["epoch"].iloc[0] == 0 and kept["epoch"].iloc[-1] == 2999
    assert np.all(np.diff(kept["epoch"]) > 0)
    np.testing.assert_array_equal(kept["value"], losses[kept["epoch"]])
    short = downsampled_curve(losses[:37])
    assert short["epoch"].tolist() == list(range(37))
    assert downsampled_curve(np.zeros(0)).empty


@pytest.mark.parametrize(
    ("value", "rounded"),
    [(0.000712345678, 0.0007123), (12345.678, 12350.0), (-0.98765432, -0.9877), (0.0, 0.0)],
)
def test_display_rounding_keeps_four_significant_figures(value, rounded):
    assert significant(value) == pytest.approx(rounded, rel=1e-12, abs=0.0)
    assert len(repr(significant(value))) <= 10


def test_a_wide_table_is_split_so_that_it_fits():
    frame = pd.DataFrame(
        np.arange(28, dtype=float).reshape(2, 14) / 7.0,
        columns=[f"c{i}" for i in range(14)],
        index=pd.Index(["a", "b"], name="metric"),
    )
    tables = markdown_table(frame).split("\n\n")
    assert len(tables) == 3
    for table in tables:
        header, rule, *rows = table.splitlines()
        assert header.startswith("| metric |") and header.count("|") - 2 <= 6
        assert [row.split(" | ")[0] for row in rows] == ["| a", "| b"]
    assert "| 0.1429 |" in tables[0] and "0.142857" not in tables[0]


def test_metadata_figures_are_no_wider_than_the_dialog():
    wide = new_figure(16.0, 4.0)
    wide.subplots().plot([0, 1], [0, 1])
    assert 400 < _png_width(png_bytes(wide)) <= MAX_IMAGE_WIDTH_PX
    small = new_figure(4.0, 3.0)
    small.subplots().plot([0, 1], [0, 1])
    assert _png_width(png_bytes(small)) <= 4.0 * 90 * 1.05  # its own dpi, not enlarged


def test_stored_frames_report_their_row_count_and_column_schema(tmp_path):
    frame = pd.DataFrame({"CL": [0.1, 0.2, 0.3], "valid": [True, False, True], "n": [1, 2, 3]})
    context = build_output_context(asset_key="runs")
    AssetStorage(base_dir=str(tmp_path)).handle_output(context, frame)
    logged = context.get_logged_metadata()
    assert logged["dagster/row_count"].value == 3
    columns = logged["dagster/column_schema"].schema.columns
    assert [(c.name, c.type) for c in columns] == [
        ("CL", "float64"),
        ("valid", "bool"),
        ("n", "int64"),
    ]
    assert frame_metadata(frame.iloc[:0])["dagster/row_count"].value == 0


def test_the_html_page_renders_tables_and_inline_images_and_escapes_html():
    image = "data:image/png;base64,iVBORw0KGgo="
    page = render_html(
        f"# T\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n![fig]({image})\n\n<b>x</b>", "T"
    )
    assert "<table>" in page and "<td>2</td>" in page
    assert re.search(r'<img src="data:image/png;base64,iVBORw0KGgo=" alt="fig"', page)
    assert "<b>x</b>" not in page and "&lt;b&gt;x&lt;/b&gt;" in page
    assert "img { max-width: 100%" in page
