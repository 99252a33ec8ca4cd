"""``report.md``: the analysis in one Markdown page (tables inline, figures linked).

The report is a list of sections, each a list of Markdown blocks: a table (its caption and its
Markdown rendering), a figure (a relative PNG link with a one-line caption) or a note.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from beexp.analysis.output import Table, to_markdown


@dataclass
class Section:
    title: str
    blocks: list[str] = field(default_factory=list)

    def table(self, table: Table, files: list[str]) -> None:
        links = ", ".join(f"[{f.rsplit('.', 1)[-1]}]({f})" for f in files)
        self.blocks.append(f"*{table.caption}* ({links})\n\n{to_markdown(table)}")

    def figure(self, files: list[str], caption: str) -> None:
        others = ", ".join(f"[{f.rsplit('.', 1)[-1]}]({f})" for f in files[1:])
        suffix = f" ({others})" if others else ""
        self.blocks.append(f"![{caption}]({files[0]})\n\n*{caption}*{suffix}")

    def note(self, text: str) -> None:
        self.blocks.append(f"> {text}")

    def text(self, text: str) -> None:
        self.blocks.append(text)


@dataclass
class Report:
    """The report under construction; :meth:`render` gives the Markdown."""

    title: str
    sections: list[Section] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def section(self, title: str) -> Section:
        section = Section(title)
        self.sections.append(section)
        return section

    def render(self) -> str:
        parts = [f"# {self.title}\n"]
        for section in self.sections:
            if not section.blocks:
                continue
            parts.append(f"## {section.title}\n")
            parts.extend(block.rstrip() + "\n" for block in section.blocks)
        if self.notes:
            parts.append("## Notes\n")
            parts.append("\n".join(f"- {note}" for note in self.notes) + "\n")
        return "\n".join(parts)
