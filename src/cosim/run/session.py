"""How a run is driven, beside what it computes: the result file it streams, the progress bar, the live status
line, the checkpoints it writes and the checkpoint it resumes from (the RunConfig fields not ``recorded``).
None of them changes a result (:mod:`cosim.run.config`)."""

from __future__ import annotations

from dataclasses import fields, replace

from .config import DEFAULTS, RunConfig


def resumed(config: RunConfig) -> tuple[RunConfig, dict | None]:
    """With ``config.resume``: the checkpoint read and ``config`` with the checkpointed run's settings (given
    ones may only repeat them; ``out`` defaults to the checkpointed run's result file). Else (config, None)."""
    if config.resume is None:
        return config, None
    from ..io import checkpoint as ckmod

    ck = ckmod.read(config.resume)
    given = {k: v for k, v in config.recorded().items() if not ckmod.same(v, DEFAULTS[k])}
    merged = ckmod.merge_arguments(ck, given)
    names = {f.name for f in fields(RunConfig)}
    changes = {k: v for k, v in merged.items() if k in names}
    if config.out is None:
        changes["out"] = ck.get("out")  # the result file goes on where it was
    return replace(config, **changes), ck


def result_writer(config: RunConfig):
    """The observer streaming the rows to ``config.out`` (CSV or Parquet by its name), or None."""
    if config.out is None:
        return None
    from ..io.observers import CsvWriter, ParquetWriter
    from ..io.outputs import check_writable, result_format

    check_writable(config.out, "out")
    writer = ParquetWriter if result_format(config.out, "out") == "parquet" else CsvWriter
    return writer(config.out, every=config.every)


def checkpointer(config: RunConfig):
    """The :class:`cosim.io.checkpoint.Checkpointer` of ``config.checkpoint``, or None."""
    if config.checkpoint is None:
        return None
    from ..io.checkpoint import Checkpointer
    from ..io.outputs import check_writable

    return Checkpointer(check_writable(config.checkpoint, "--checkpoint"), config.checkpoint_every,
                        config.recorded(), config.out)


def observers(config: RunConfig) -> tuple[list, list[str] | None]:
    """The observers beside the recorder (the user's, the result writer, the live view) and the recorded extras
    (``record`` with the ``live`` variables not in it)."""
    found = list(config.observers)
    writer = result_writer(config)
    if writer is not None:
        found.append(writer)
    record = config.record
    if config.live:
        from .realtime import LiveView

        record = [*(record or []), *(v for v in config.live if v not in (record or []))]
        found.append(LiveView(config.live))
    return found, record


def shows_progress(config: RunConfig) -> bool:
    """A progress bar, unless asked not to or the live status line holds stderr (one line at a time)."""
    return config.progress and not config.live
