"""slung-eval: compare controllers on the slung-load benchmark, report, benchmark.

slung-eval                      the paper study (vi-ddp, euler-ddp, ppo, reference on the
                                three maneuvers, ...) into results/, then its report
slung-eval run [options]        a study from flags or a TOML/YAML file (resumable)
slung-eval report DIR           markdown + HTML report with the figures
slung-eval bench [NAME ...]     the registered benchmarks, as ratios side by side
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from slung_env.evaluation.study import BUILTIN_STUDIES, CONDITIONS, load_study, parse_study

DEFAULT_OUT = Path("results")
MATRIX_FLAGS = ("controllers", "maneuvers", "seeds", *CONDITIONS)


def _run_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "run",
        help="run a study (resumable)",
        description="Run a study: controllers x maneuvers x seeds x conditions. Give a study "
        f"(a built-in name: {', '.join(BUILTIN_STUDIES)}, or a .toml/.yaml file) or the matrix "
        "as flags; with neither, the built-in 'paper' study.",
        epilog="Controller options can load files: ppo's policy_dir is unpickled (model.zip, "
        "vecnormalize.pkl), which can run arbitrary code, so a policy directory is trusted "
        "code: use only ones you trust.",
    )
    p.add_argument("--study", help="built-in study name or study file")
    p.add_argument("--name", default="cli", help="study name when the matrix comes from flags")
    p.add_argument("--controllers", nargs="+", metavar="NAME", help="registered controllers")
    p.add_argument("--maneuvers", nargs="+", metavar="NAME")
    p.add_argument("--seeds", nargs="+", metavar="N", help="integers or ranges like 0-9")
    p.add_argument("--observation-mode", nargs="+", dest="observation_mode", metavar="MODE")
    p.add_argument("--navigation-errors", nargs="+", dest="navigation_errors", metavar="on|off")
    p.add_argument("--wind-speed", nargs="+", dest="wind_speed", metavar="M_PER_S")
    p.add_argument("--wind-direction", nargs="+", dest="wind_direction", metavar="DEG",
                   help="the heading the wind blows to, degrees from north to east")
    p.add_argument("--turbulence", nargs="+", metavar="LEVEL")
    p.add_argument("--planner-dt", nargs="+", dest="planner_dt", metavar="S|default")
    p.add_argument("--planner-wind", nargs="+", dest="planner_wind", metavar="on|off",
                   help="planners plan in the estimated wind (on, their default) or still air")
    p.add_argument("--latency", nargs="+", metavar="off|measured|S")
    p.add_argument("--randomization", nargs="+", metavar="off|mass_length")
    p.add_argument("--duration", type=float, help="shorten every maneuver to this many seconds")
    p.add_argument("--camera-scale", type=int, dest="camera_scale", help="render every n-th px")
    _common_run_flags(p)
    return p


def _common_run_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="run directory (default: results)")
    p.add_argument("--backend", choices=("process", "serial", "ray"), default="process")
    p.add_argument("--workers", type=int, help="parallel episodes (default: one per core)")
    p.add_argument("--ray-address", help="Ray cluster address (default: a local instance)")
    existing = p.add_mutually_exclusive_group()
    existing.add_argument(
        "--resume",
        action="store_true",
        help="take up another study's directory, or results of another code version (git "
        "commit, package version), keeping its finished episodes that belong to this study "
        "(the same study of the same code resumes by itself)",
    )
    existing.add_argument("--overwrite", action="store_true", help="delete the old results")
    p.add_argument(
        "--keep-failed",
        action="store_true",
        help="count failed episodes as done (by default they run again on resume)",
    )
    p.add_argument("--no-report", action="store_true", help="do not write the report after")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="slung-eval",
        description=__doc__.splitlines()[0],
        epilog="With no subcommand: `slung-eval run` with the paper study into results/.",
    )
    sub = parser.add_subparsers(dest="command")
    _run_parser(sub)
    rp = sub.add_parser("report", help="write the report of a run directory")
    rp.add_argument("directory", type=Path, nargs="?", default=DEFAULT_OUT)
    rp.add_argument("--no-html", action="store_true", help="markdown only")
    bp = sub.add_parser("bench", help="run the registered benchmarks")
    bp.add_argument("names", nargs="*", help="benchmarks (default: all registered)")
    bp.add_argument("--quick", action="store_true", help="few repeats: a smoke run")
    bp.add_argument("--out", type=Path, help="also write the tables to this markdown file")
    bp.add_argument("--no-progress", action="store_true")
    return parser


def _study_from_flags(args: argparse.Namespace):
    matrix = {k: getattr(args, k) for k in MATRIX_FLAGS if getattr(args, k) is not None}
    settings = {k: getattr(args, k) for k in ("duration", "camera_scale")}
    if args.study is not None:
        given = [
            f"--{k.replace('_', '-')}"
            for k in (*matrix, *[k for k, v in settings.items() if v is not None])
        ]
        if given:
            raise ValueError(f"{', '.join(given)}: give either --study or the matrix flags")
        return load_study(args.study)
    if not matrix:
        return load_study("paper")
    missing = [f"--{k}" for k in ("controllers", "maneuvers") if k not in matrix]
    if missing:
        raise ValueError(f"{', '.join(missing)}: needed when the matrix comes from flags")
    study = {"name": args.name, "block": [{"name": args.name, **matrix}]}
    study.update({k: v for k, v in settings.items() if v is not None})
    return parse_study(study, "flags")


def _run(args: argparse.Namespace) -> int:
    from slung_env.evaluation.runner import run_study

    study = _study_from_flags(args)
    existing = "resume" if args.resume else "overwrite" if args.overwrite else "refuse"
    summary = run_study(
        study,
        args.out,
        backend=args.backend,
        workers=args.workers,
        existing=existing,
        ray_address=args.ray_address,
        progress=not args.no_progress,
        keep_failed=args.keep_failed,
    )
    print(
        f"{summary.directory}: study {study.name!r} {summary.outcome}; {summary.planned} "
        f"episodes, {summary.already_done} were done, ran {summary.ran}, "
        f"{summary.failed} failed"
    )
    if summary.ended_by_environment:
        print(
            f"{summary.ended_by_environment} of the study's episodes were ended by the "
            "environment (a collision or ground contact: results, in the failure column)"
        )
    if not args.no_report:
        _report(args.out, html=True)
    n = summary.failed_total
    if n:
        kept = f" ({summary.kept_failed} kept from before)" if summary.kept_failed else ""
        print(
            f"{n} episode{'s' if n > 1 else ''} failed{kept}: see the failure column of "
            f"{summary.directory / 'episodes.jsonl'} (or the report); the same command runs "
            "them again (--keep-failed keeps them); exit status 1"
        )
        return 1
    return 0


def _report(directory: Path, html: bool) -> int:
    from slung_env.evaluation.report import write_report

    path = write_report(directory, html=html)
    print(f"report: {path}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from slung_env.evaluation.benchmarks import run_benchmarks

    tables = run_benchmarks(args.names or None, quick=args.quick, progress=not args.no_progress)
    text = "\n\n".join(t.to_markdown() for t in tables)
    print(text)
    if args.out is not None:
        from slung_env.evaluation.store import atomic_write_text

        atomic_write_text(args.out, text + "\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or (argv[0].startswith("--") and argv[0] not in ("-h", "--help")):
        argv = ["run", *argv]  # the main job: `slung-eval` is `slung-eval run`
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            if args.workers is not None and args.workers < 1:
                raise ValueError(f"--workers: must be >= 1, got {args.workers}")
            return _run(args)
        if args.command == "report":
            return _report(args.directory, html=not args.no_html)
        return _bench(args)
    except ValueError as err:
        parser.exit(2, f"slung-eval: error: {err}\n")
    except OSError as err:  # the disk, not the input: e.g. full, or a directory gone
        parser.exit(1, f"slung-eval: error: {err}\n")
    except KeyboardInterrupt:
        parser.exit(130, "slung-eval: interrupted; the finished episodes are saved, rerun the "
                    "same command to resume\n")  # fmt: skip


def bench_main(argv: list[str] | None = None) -> int:
    """`slung-bench [NAME ...]`: the same as `slung-eval bench [NAME ...]`."""
    argv = sys.argv[1:] if argv is None else list(argv)
    return main(["bench", *argv])


if __name__ == "__main__":
    raise SystemExit(main())
