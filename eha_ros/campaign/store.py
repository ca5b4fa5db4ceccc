"""The results store: a directory of Parquet files, one per chunk, written as chunks finish.

``DIR/campaign.json`` says which campaign the results belong to (its fingerprint, the
file, the sample count, the chunk size, the varied names and the metrics with their
limits); ``DIR/chunks/chunk-<first sample>.parquet`` holds the rows of one finished
chunk, one row per sample (``run_kinds``). Each chunk file is written under a temporary
name and renamed into place, so a killed campaign leaves only whole chunks: resuming
runs the chunks that have no file, and the results hold each sample exactly once.
"""

import json
import os
import re
from typing import Dict, Iterable, List, Optional

import pyarrow as pa
import pyarrow.parquet as pq

from .campaign_file import Campaign

__all__ = ['read_meta', 'read_results', 'ResultStore', 'StoreError']

META = 'campaign.json'
CHUNKS = 'chunks'
_CHUNK = re.compile(r'chunk-(\d{9})\.parquet\Z')


class StoreError(ValueError):
    """A results directory that cannot be used for this; the message says why."""


def _value_type(values: Iterable[object]) -> pa.DataType:
    """Return the column type of varied values: bool, int64, float64 or string."""
    values = list(values)
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


def _schema(campaign: Campaign, metrics: list) -> pa.Schema:
    fields = [('sample', pa.int64()), ('status', pa.string()), ('error', pa.string()),
              ('passed', pa.bool_()), ('failed_items', pa.string())]
    for name, distribution in {**campaign.grid, **campaign.vary}.items():
        kind = _value_type(distribution.values) if distribution.kind == 'list' \
            else pa.float64()
        fields.append((name, kind))
    for metric in metrics:
        fields.append((metric.name, pa.float64()))
        if metric.limit is not None:
            fields.append(('margin.' + metric.name, pa.float64()))
    return pa.schema(fields)


def _limit(limit):
    return None if limit is None else {'min': limit.minimum, 'max': limit.maximum}


class ResultStore:
    """One campaign's results directory, opened to write the chunks still missing."""

    def __init__(self, directory: str, campaign: Campaign, metrics: list,
                 resume: bool = False) -> None:
        """Create the store, or with ``resume`` reopen one of the same campaign.

        :raises StoreError: ``directory`` holds results already (without ``resume``),
            holds another campaign's, or has none to resume.
        """
        self.directory = directory
        self.schema = _schema(campaign, metrics)
        meta = {
            'fingerprint': campaign.fingerprint, 'campaign': campaign.path,
            'name': campaign.name, 'description': campaign.description, 'run': campaign.run,
            'samples': campaign.samples, 'total': campaign.total, 'seed': campaign.seed,
            'chunk_size': campaign.chunk_size,
            'grid': {name: list(d.values) for name, d in campaign.grid.items()},
            'varied': {name: {'kind': d.kind, 'relative': d.relative}
                       for name, d in {**campaign.grid, **campaign.vary}.items()},
            'metrics': [{'name': m.name, 'limit': _limit(m.limit)} for m in metrics],
        }
        existing = os.path.join(directory, META)
        if os.path.exists(existing):
            if not resume:
                raise StoreError(f'{directory}: holds results already; --resume finishes '
                                 'them, or choose another --out')
            old = read_meta(directory)
            if old.get('fingerprint') != meta['fingerprint']:
                raise StoreError(f'{directory}: holds the results of another campaign (or '
                                 'another sample count or chunk size): not resumed')
        elif resume and os.path.isdir(directory) and os.listdir(directory):
            raise StoreError(f'{directory}: not a campaign results directory ({META} '
                             'missing): nothing to resume')
        os.makedirs(os.path.join(directory, CHUNKS), exist_ok=True)
        if not os.path.exists(existing):
            _write_atomic(existing, json.dumps(meta, indent=1).encode())
        self.done = self._finished()

    def _finished(self) -> Dict[int, str]:
        found = {}
        for name in os.listdir(os.path.join(self.directory, CHUNKS)):
            match = _CHUNK.match(name)
            if match:
                found[int(match.group(1))] = os.path.join(self.directory, CHUNKS, name)
        return found

    def write_chunk(self, start: int, rows: List[dict]) -> None:
        """Write the rows of the chunk starting at sample ``start`` (whole, or not at all)."""
        table = pa.Table.from_pylist(rows, schema=self.schema)
        path = os.path.join(self.directory, CHUNKS, f'chunk-{start:09d}.parquet')
        temporary = path + '.partial'
        pq.write_table(table, temporary)
        os.replace(temporary, path)
        self.done[start] = path


def _write_atomic(path: str, data: bytes) -> None:
    temporary = path + '.partial'
    with open(temporary, 'wb') as stream:
        stream.write(data)
    os.replace(temporary, path)


def read_meta(directory: str) -> dict:
    """Return the campaign description of a results directory.

    :raises StoreError: not a results directory.
    """
    path = os.path.join(directory, META)
    try:
        with open(path, encoding='utf-8') as stream:
            return json.load(stream)
    except (OSError, ValueError) as error:
        raise StoreError(f'{directory}: not a campaign results directory ({error})') from None


def read_results(directory: str, columns: Optional[List[str]] = None) -> pa.Table:
    """Return every finished sample's row of ``directory``, sorted by sample.

    :raises StoreError: not a results directory.
    """
    read_meta(directory)
    folder = os.path.join(directory, CHUNKS)
    paths = sorted(os.path.join(folder, name) for name in os.listdir(folder)
                   if _CHUNK.match(name))
    if not paths:
        raise StoreError(f'{directory}: no finished chunk yet')
    table = pa.concat_tables([pq.read_table(path, columns=columns) for path in paths])
    return table.sort_by('sample') if 'sample' in table.column_names else table
