"""The batch commands of `fwguide`: `sweep` and `reproduce`; `register(app)` adds them to the CLI
(cli.py calls it: this module does not import cli, so the two do not import each other)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from fwguide.cli_io import cannot_write, console, fail, in_place_folder, raise_if_terminated


def _progress() -> Progress:
    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TimeRemainingColumn(), console=console, transient=False)


def sweep(
    sweep_file: Path = typer.Argument(..., metavar="SWEEP", help="Sweep TOML file (base scenario + [grid] / [random]).",
                                      show_default=False),
    out: str = typer.Option(..., "--out", "-o", help="Output folder (created if missing; resumed in place).",
                            show_default=False),
    workers: int | None = typer.Option(None, "--workers", help="Start a Dask LocalCluster with N worker processes."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="Use an existing Dask cluster, e.g. tcp://host:8786."),
    processes: int | None = typer.Option(None, "--processes",
                                         help="Without Dask: local worker processes (default: one per core; 1 = this process)."),
    chunk_size: int = typer.Option(100, "--chunk-size", help="Runs per committed chunk (fixed for a folder once started)."),
) -> None:
    """Fly every run of SWEEP and write OUT/results.parquet (one row per run: run_id, the swept
    parameters, seed, status, error, every metric). Interrupted? Run the same command again: the
    committed chunks are kept, the rest is flown, no run twice."""
    from fwguide.experiments.batch.sweep import MANIFEST, RESULTS, run_sweep
    from fwguide.experiments.batch.sweep_spec import SweepError, load_sweep

    if workers is not None and scheduler is not None:
        fail("--workers and --scheduler: give one (a LocalCluster of N workers, or an existing cluster)")
    if workers is not None and not 1 <= workers <= 256:
        fail(f"--workers: {workers!r}; allowed: 1 to 256")
    if processes is not None and not 1 <= processes <= 256:
        fail(f"--processes: {processes!r}; allowed: 1 to 256")
    if processes is not None and (workers is not None or scheduler is not None):
        fail("--processes is for local runs without Dask; drop it with --workers/--scheduler")
    if not 1 <= chunk_size <= 100_000:
        fail(f"--chunk-size: {chunk_size!r}; allowed: 1 to 100000")
    if scheduler is not None and not scheduler.strip():
        fail("--scheduler: empty address; allowed: e.g. tcp://host:8786")
    try:
        spec = load_sweep(sweep_file)
    except SweepError as exc:
        fail(str(exc))
    out_dir = in_place_folder(out, [sweep_file], (RESULTS, MANIFEST))
    where = (f"Dask cluster {scheduler}" if scheduler else f"Dask LocalCluster of {workers}" if workers
             else f"{processes or 'one per core'} local process(es)")
    console.print(f"{spec.runs} runs ({spec.grid_points} grid points × {spec.count}) on {where}")
    try:
        with _progress() as progress:
            task = progress.add_task("sweep", total=spec.runs)
            def advance(n: int) -> None:
                raise_if_terminated()  # a SIGTERM noted inside llvmlite stops the sweep here
                progress.advance(task, n)

            outcome = run_sweep(spec, out_dir, chunk_size=chunk_size, workers=processes, dask_workers=workers,
                                scheduler=scheduler, progress=advance)
    except SweepError as exc:
        fail(str(exc))
    except OSError as exc:
        cannot_write(out_dir, exc)
    console.print(f"{outcome.runs} runs, {outcome.failed} failed; chunks flown {outcome.chunks_computed}, "
                  f"kept from before {outcome.chunks_reused}")
    console.print(f"results: {outcome.results}")


def reproduce(
    out: str = typer.Option(..., "--out", "-o", help="Output folder (created if missing; resumed in place).",
                            show_default=False),
    quick: bool = typer.Option(False, "--quick", help="Coarser steps and fewer Monte Carlo runs (≈ 2–3 min)."),
    fresh: bool = typer.Option(False, "--fresh", help="Recompute every step (default: reuse finished steps in OUT)."),
) -> None:
    """Run every experiment and judge the thesis's claims C1–C12: OUT/report.html (self-contained,
    one section per chapter) and OUT/claims.json. Interrupted? The same command resumes from the
    last finished step."""
    from fwguide.experiments.report.reproduce import STEPS, reproduce as run_reproduce

    out_dir = in_place_folder(out, (), ("report.html", "claims.json"))
    with _progress() as progress:
        task = progress.add_task("reproduce", total=len(STEPS))
        seen: list[str] = []

        def advance(name: str) -> None:
            raise_if_terminated()  # a SIGTERM noted inside llvmlite stops the reproduce here
            if seen:
                progress.advance(task)
            seen.append(name)
            progress.update(task, description=f"reproduce: {name}")

        try:
            written, claims = run_reproduce(out_dir, quick=quick, fresh=fresh, progress=advance)
        except OSError as exc:
            cannot_write(out_dir, exc)
        progress.advance(task)
    verdicts = ", ".join(f"{c['id']} {c['verdict']}" for c in claims)
    console.print(f"claims: {verdicts}")
    console.print(f"results: {out_dir}/ ({', '.join(p.name for p in written)}); open {written[0]}")


def register(app: typer.Typer) -> None:
    """Add `sweep` and `reproduce` to `app`."""
    app.command()(sweep)
    app.command()(reproduce)
