"""The results store: whole chunks only, refused when it belongs to another campaign."""

import json
import os

from campaign_cases import SCENARIO, write_campaign
from eha_ros.campaign.campaign_file import load_campaign
from eha_ros.campaign.run_kinds import RUN_KINDS
from eha_ros.campaign.store import read_meta, read_results, ResultStore, StoreError
import pyarrow.parquet as pq
import pytest


def _store(tmp_path, resume=False, samples=6):
    campaign = load_campaign(write_campaign(tmp_path, SCENARIO, samples=samples, chunk_size=3))
    kind = RUN_KINDS[campaign.run]
    return campaign, ResultStore(str(tmp_path / 'out'), campaign, kind.metrics(campaign),
                                 resume)


def test_chunks_are_written_whole_and_read_back_sorted(tmp_path):
    campaign, store = _store(tmp_path)
    kind = RUN_KINDS[campaign.run]
    store.write_chunk(3, kind.run_chunk(campaign, 3, 6))
    store.write_chunk(0, kind.run_chunk(campaign, 0, 3))
    table = read_results(str(tmp_path / 'out'))
    assert table.column('sample').to_pylist() == list(range(6))
    assert not [name for name in os.listdir(tmp_path / 'out' / 'chunks')
                if name.endswith('.partial')]
    # Each chunk is a Parquet file any reader opens: the schema names every column.
    part = pq.read_table(str(tmp_path / 'out' / 'chunks' / 'chunk-000000000.parquet'))
    assert {'sample', 'status', 'error', 'passed', 'failed_items', 'fault.supply_factor',
            'fault.onset_s', 'peak_error_rad', 'margin.peak_error_rad'} <= set(
                part.column_names)
    meta = read_meta(str(tmp_path / 'out'))
    assert meta['total'] == 6 and meta['fingerprint'] == campaign.fingerprint
    assert {'name': 'peak_error_rad', 'limit': {'min': None, 'max': 0.02}} in meta['metrics']
    json.dumps(meta)


def test_a_store_is_reopened_only_to_resume_the_same_campaign(tmp_path):
    campaign, store = _store(tmp_path)
    store.write_chunk(0, RUN_KINDS[campaign.run].run_chunk(campaign, 0, 3))
    with pytest.raises(StoreError, match='holds results already; --resume'):
        _store(tmp_path)
    assert set(_store(tmp_path, resume=True)[1].done) == {0}
    with pytest.raises(StoreError, match='another campaign'):
        _store(tmp_path, resume=True, samples=7)


def test_a_directory_that_is_no_store_is_refused(tmp_path):
    (tmp_path / 'out').mkdir()
    (tmp_path / 'out' / 'notes.txt').write_text('mine')
    with pytest.raises(StoreError, match='nothing to resume'):
        _store(tmp_path, resume=True)
    with pytest.raises(StoreError, match='not a campaign results directory'):
        read_results(str(tmp_path / 'out'))
