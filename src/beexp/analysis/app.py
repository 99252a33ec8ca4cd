"""``beexp figures [key=value ...]``: the tables and figures of thesis §5 from the result store.

Compose ``conf/figures.yaml`` with the overrides, read the store, check the request, build
every output in a hidden staging folder inside ``out`` and publish it file by file. Bad input
(an unknown key, a bad value, an empty or missing store, an unknown method) ends with one line
on stderr and status 2, before anything is written.

Common keys (all: :class:`beexp.analysis.config.FiguresSchema`):

    store.root=runs         the result store
    out=analysis            tables/, figures/ and report.md go here
    reference=NAME          paired comparisons against NAME (default: model, else best alpha_*)
    methods=[a,b]           analyse only these methods, in this order
    snapshot.method=NAME    episode snapshot of NAME (default: first replayable method)
    snapshot.episode=0      ... of this episode
    snapshot.checkpoint=P   model checkpoint to replay a `model` run

Options:

    -h, --help              this text
    -c job, --cfg job       print the composed config (resolved YAML) and exit, as Hydra's
                            --cfg does for eval and train (also --cfg all; --resolve accepted)

Examples:

    beexp figures                                        # runs/ -> analysis/
    beexp figures store.root=runs out=analysis reference=alpha_0.2
    beexp figures methods=[alpha_0.2,alpha_5.0] snapshot.episode=3
    beexp figures --cfg job out=paper                    # what would run

Output: out/report.md, out/tables/ (Markdown, LaTeX, CSV), out/figures/ (PNG, PDF, GIF).
A progress bar counts the sections on a terminal (stderr) only.
"""

from __future__ import annotations

import sys
from pathlib import Path

from beexp.errors import BeexpError, os_error_text, report

PROG = "beexp figures"


def fail(message: str) -> int:
    return report(message, PROG)


def main(argv: list[str]) -> int:
    """Run the analysis; returns 0, or 2 for bad input (with one line on stderr)."""
    argv = list(argv)
    if any(a in ("-h", "--help") for a in argv):
        print(f"usage: {PROG} [--cfg job] [key=value ...]\n\n{__doc__}")
        return 0
    try:
        argv, show_config = _config_flag(argv)
    except BeexpError as exc:
        return fail(str(exc))
    from beexp.analysis import pipeline
    from beexp.analysis.config import compose
    from beexp.analysis.data import load_store
    from beexp.analysis.output import Staging
    from beexp.experiment.progress import progress_bar

    try:
        settings = compose(argv)
        if show_config:
            from omegaconf import OmegaConf

            print(OmegaConf.to_yaml(OmegaConf.structured(settings), resolve=True), end="")
            return 0
        out = Path(settings.out)
        if out.exists() and not out.is_dir():
            raise BeexpError(f"out={out}: exists and is not a folder")
        data = load_store(
            settings.store.root,
            settings.methods,
            settings.runs,
            settings.expected_methods,
            env=settings.env_label,
        )
        request = pipeline.check_request(settings, data, argv)
    except BeexpError as exc:
        return fail(str(exc))
    except OSError as exc:  # an unreadable store
        return fail(f"cannot read: {os_error_text(exc)}")
    created = not out.exists()
    try:
        # sections done / total, on a terminal only
        bar = progress_bar(len(pipeline.SECTIONS), PROG, unit="section", leave=False)
        bar.set_postfix_str(pipeline.SECTIONS[0])
        with bar, Staging(out) as staging:
            result = pipeline.build(settings, data, request, staging, progress=bar)
            published = staging.publish()
    except BeexpError as exc:
        return fail(str(exc))
    except OSError as exc:  # a read-only or full out: the staged files are removed
        return fail(_write_error(out, exc))
    finally:
        if created:
            _remove_if_empty(out)
    for warning in result.warnings:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    print(
        f"{PROG}: {len(published)} files in {out}/ for {len(data.methods)} method(s); "
        f"see {out / 'report.md'}"
    )
    return 0


def _config_flag(argv: list[str]) -> tuple[list[str], bool]:
    """(overrides, show_config) from ``argv``: Hydra's ``--cfg job|all`` / ``-c`` and
    ``--resolve`` (the YAML is always resolved); ``--cfg hydra`` has nothing to show."""
    rest, show = [], False
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg in ("--cfg", "-c") or arg.startswith("--cfg="):
            value = (
                arg.split("=", 1)[1] if "=" in arg else (argv[i + 1] if i + 1 < len(argv) else "")
            )
            i += 1 if "=" in arg else 2
            if value not in ("job", "all"):
                raise BeexpError(
                    f"--cfg {value or '(missing)'}: give --cfg job (figures has no Hydra config)"
                )
            show = True
            continue
        if arg != "--resolve":
            rest.append(arg)
        i += 1
    return rest, show


def _write_error(out: Path, exc: OSError) -> str:
    """One line for an ``out`` that could not be written: the path and the error."""
    return f"out={out}: cannot write there: {os_error_text(exc)}"


def _remove_if_empty(out: Path) -> None:
    """Leave no empty ``out`` behind when a run that created it failed before publishing."""
    try:
        out.rmdir()
    except OSError:
        pass


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
