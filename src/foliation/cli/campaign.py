"""``foliation campaign``: run a planning campaign into a database, report on it.

    foliation campaign run CAMPAIGN.yaml -o results.db [--jobs N] [--executor local|ray]
                           [--address ADDR] [--resume] [--force] [--store-paths] [-q]
    foliation campaign report results.db -o OUTDIR

``run`` exits 0 when every run is recorded (solved or not: failures are results), 2 on
bad input (a malformed campaign file, a planner setting that does not fit a problem, an
external solver whose environment is missing, an existing database without ``--resume``
or ``--force``: all checked before any run starts), 130/143 when interrupted (the runs
recorded stay; ``--resume`` continues).
A progress bar (tqdm) on stderr shows finished, failed and remaining runs with an ETA,
unless ``-q`` or stderr is not a terminal.
"""

from __future__ import annotations

import argparse
import logging
import sys

from foliation.cli.common import EXIT_OK, interrupts, positive

__all__ = ["add_parser", "run"]

log = logging.getLogger("foliation")


def add_parser(sub) -> argparse.ArgumentParser:
    c = sub.add_parser("campaign", help="run a planning campaign (many runs) and report on it")
    csub = c.add_subparsers(dest="campaign_command", required=True)
    r = csub.add_parser("run", help="run a campaign file into a results database")
    r.add_argument("campaign", help="campaign file (YAML)")
    r.add_argument("--output", "-o", required=True, help="results database (SQLite) to write")
    r.add_argument("--jobs", "-j", type=positive(int), help="runs at once (default: the CPUs)")
    r.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray (extra 'ray')")
    r.add_argument("--address", help="Ray cluster address (default: a local Ray instance)")
    r.add_argument("--resume", action="store_true", help="continue an interrupted campaign's database")
    r.add_argument("--force", action="store_true", help="replace an existing database")
    r.add_argument("--store-paths", action="store_true",
                   help="write each solution's path file (gzip) in OUTPUT.paths/")
    p = csub.add_parser("report", help="plots and a table of medians from a results database")
    p.add_argument("database", help="results database (SQLite)")
    p.add_argument("--output", "-o", required=True, help="folder to write the plots and report.md into")
    return c


def run(args) -> int:
    if args.campaign_command == "report":
        return _report(args)
    with interrupts():
        return _run(args)


def _report(args) -> int:
    from foliation.campaign.report import write_report

    for f in write_report(args.database, args.output):
        log.info("wrote %s", f)
    return EXIT_OK


def _run(args) -> int:
    from foliation.campaign.checks import check_runs
    from foliation.campaign.engine import run_campaign
    from foliation.campaign.executors import make_executor
    from foliation.campaign.spec import load_campaign
    from foliation.errors import FoliationError

    if args.resume and args.force:
        raise FoliationError("--resume and --force: give one (continue the database, or replace it)")
    if args.address and args.executor != "ray":
        raise FoliationError("--address: only with --executor ray")
    campaign = load_campaign(args.campaign)
    check_runs(campaign)  # before an executor starts or the database is written
    executor = make_executor(args.executor, args.jobs, args.address)
    bar = _progress_bar(args.quiet, campaign.run_count)
    try:
        counts = run_campaign(campaign, args.output, executor, resume=args.resume, force=args.force,
                              store_paths=True if args.store_paths else None,
                              progress=bar.update if bar else None, checked=True)
    finally:
        if bar:
            bar.close()
        close = getattr(executor, "close", None)
        if close is not None:
            close()
    log.info("%s: %d runs recorded (%d solved, %d not), %d recorded before; %s", campaign.name,
             counts["recorded"], counts["solved"], counts["failed"], counts["done_before"], args.output)
    return EXIT_OK


class _Bar:
    """tqdm's bar fed by the engine's run events."""

    def __init__(self, total: int):
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="run", file=sys.stderr)
        self.started = False

    def update(self, ev) -> None:
        if not self.started:  # a resumed campaign starts at the runs already recorded
            self.bar.n = ev.done - 1
            self.started = True
        self.bar.update(ev.done - self.bar.n)
        self.bar.set_postfix(failed=ev.failed, remaining=ev.total - ev.done, refresh=False)

    def close(self) -> None:
        self.bar.close()


def _progress_bar(quiet: bool, total: int) -> _Bar | None:
    if quiet or not sys.stderr.isatty():
        return None
    return _Bar(total)
