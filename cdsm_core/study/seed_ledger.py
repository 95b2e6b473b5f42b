"""The held-out seeds already looked at: a held-out set that has steered a decision is
training data from then on, so every evaluation is written down with the seeds it consumed
and the protocol it ran under, and a new evaluation on consumed seeds is refused unless it
says so (``cdsm campaign --reuse-held-out``), in which case the report says so too.

The ledger is a YAML file beside the results (``bench/campaign/seed_ledger.yaml``)::

    consumed:
      - {first: 100000, last: 100199, protocol: 'protocol.md@1a2b3c4d5e6f', date: 2026-12-16,
         laws: [theorem1, pid], reused: false, note: '...'}
"""
from __future__ import annotations

import datetime as _dt
import hashlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml


class EvaluationRefused(ValueError):
    """An evaluation refused before it ran: held-out seeds an earlier one consumed, seeds
    outside the held-out range, or no written protocol."""


@dataclass(frozen=True)
class Entry:
    first: int
    last: int
    protocol: str
    date: str
    laws: list = field(default_factory=list)
    reused: bool = False
    note: str = ''

    @property
    def seeds(self) -> range:
        return range(self.first, self.last + 1)

    def describe(self) -> str:
        return f'{self.first}..{self.last} ({self.date}, {self.protocol}{", reused" if self.reused else ""})'


def load(path: Path) -> list[Entry]:
    """The ledger's entries (none if the file does not exist)."""
    path = Path(path)
    if not path.exists():
        return []
    data = yaml.safe_load(path.read_text()) or {}
    entries = []
    for i, item in enumerate(data.get('consumed') or []):
        try:
            entry = Entry(int(item['first']), int(item['last']), str(item['protocol']), str(item['date']),
                          list(item.get('laws') or []), bool(item.get('reused', False)), str(item.get('note', '')))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'{path}: consumed[{i}]: {exc!r}: each entry needs first, last, protocol, date') from None
        if entry.last < entry.first:
            raise ValueError(f'{path}: consumed[{i}]: last {entry.last} < first {entry.first}')
        entries.append(entry)
    return entries


def overlapping(seeds: range, entries: list[Entry]) -> list[Entry]:
    """The entries that consumed any of ``seeds``."""
    return [e for e in entries if seeds.start <= e.last and e.first < seeds.stop]


def first_fresh(held_out: range, entries: list[Entry]) -> int:
    """The first seed of ``held_out`` after every consumed seed inside it."""
    return max([held_out.start] + [e.last + 1 for e in overlapping(held_out, entries)])


def choose(held_out: range, entries: list[Entry], runs: int, start: int | None = None,
           reuse: bool = False) -> tuple[range, list[Entry]]:
    """The seeds an evaluation of ``runs`` realisations uses: from ``start`` (default: the
    first fresh one) within the held-out range.  Consumed seeds among them raise
    :class:`EvaluationRefused` naming who consumed them, unless ``reuse``; returns the seeds and
    the entries they overlap (empty when fresh)."""
    first = first_fresh(held_out, entries) if start is None else start
    seeds = range(first, first + runs)
    if seeds.start < held_out.start or seeds.stop > held_out.stop:
        raise EvaluationRefused(f'seeds {seeds.start}..{seeds.stop - 1} are not all in the held-out range '
                            f'{held_out.start}..{held_out.stop - 1} (config/uncertainty.yaml seeds.held_out)')
    hit = overlapping(seeds, entries)
    if hit and not reuse:
        raise EvaluationRefused(f'held-out seeds {seeds.start}..{seeds.stop - 1} were consumed already: '
                            + '; '.join(e.describe() for e in hit)
                            + f'. Fresh seeds start at {first_fresh(held_out, entries)}; '
                            '--reuse-held-out evaluates on them anyway (and the report says so)')
    return seeds, hit


def protocol_id(path: Path) -> str:
    """``name@sha256[:12]`` of the protocol text an evaluation ran under."""
    path = Path(path)
    return f'{path.name}@{hashlib.sha256(path.read_bytes()).hexdigest()[:12]}'


def record(path: Path, seeds: range, protocol: str, laws, reused: bool, note: str = '',
           date: str | None = None) -> Entry:
    """Append one consumption to the ledger (created if missing), keeping what is there."""
    path = Path(path)
    entry = Entry(seeds.start, seeds.stop - 1, protocol, date or _dt.date.today().isoformat(),
                  list(laws), bool(reused), note)
    entries = load(path) + [entry]
    header = ('# Held-out seeds consumed by evaluations (cdsm_core/study/seed_ledger.py): appended by\n'
              '# `cdsm campaign --stage evaluate`; an evaluation on seeds listed here is refused\n'
              '# unless --reuse-held-out.\n')
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + yaml.safe_dump({'consumed': [asdict(e) for e in entries]}, sort_keys=False))
    return entry


def report_section(entries: list[Entry], reused: list[Entry] | None = None) -> list[str]:
    """Markdown lines for the campaign report: every consumption, and a warning if the
    results in hand reused consumed seeds."""
    lines = ['## Held-out seeds consumed', '',
             '| seeds | date | protocol | laws | reused | note |', '|---|---|---|---|---|---|']
    lines += [f'| {e.first}..{e.last} | {e.date} | {e.protocol} | {", ".join(e.laws)} | '
              f'{"yes" if e.reused else "no"} | {e.note} |' for e in entries]
    if reused:
        lines += ['', '**These results reuse held-out seeds consumed earlier** ('
                  + '; '.join(e.describe() for e in reused) + '): they are not a first look at fresh data.']
    return lines + ['']
