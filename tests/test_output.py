"""Markdown and LaTeX rendering of a table (beexp.analysis.output): escapes, bold, marks."""

from __future__ import annotations

import pandas as pd

from beexp.analysis.output import Table, to_latex, to_markdown


def test_markdown_and_latex_rendering():
    text = pd.DataFrame({"a_b": ["1 ± 2", "50 %"]}, index=pd.Index(["x|y", "z_1"], name="m"))
    table = Table(
        "t",
        "caption & more",
        pd.DataFrame(),
        text,
        bold=pd.DataFrame({"a_b": [True, False]}, index=text.index),
        marks={"a_b": "↑"},
    )
    markdown = to_markdown(table)
    assert "| m | a_b |" in markdown and "x\\|y" in markdown and "**1 ± 2** ↑" in markdown
    latex = to_latex(table)
    assert r"\caption{caption \& more}" in latex and r"z\_1 & 50 \% \\" in latex
    assert r"\textbf{1 $\pm$ 2}$\uparrow$" in latex
