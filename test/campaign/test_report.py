"""The report: intervals and rank correlations against scipy, the summary of a store."""

from campaign_cases import SCENARIO, write_campaign
from eha_ros.campaign.campaign_file import load_campaign
from eha_ros.campaign.report import (format_summary, load_report, rank_correlation,
                                     wilson_interval, write_plots)
from eha_ros.campaign.run_kinds import RUN_KINDS
from eha_ros.campaign.store import ResultStore
import numpy as np
import pytest
from scipy import stats


@pytest.mark.parametrize('successes, trials', [(0, 10), (3, 10), (10, 10), (487, 1000),
                                               (1, 3)])
def test_the_wilson_interval_is_scipys(successes, trials):
    expected = stats.binomtest(successes, trials).proportion_ci(0.95, method='wilson')
    low, high = wilson_interval(successes, trials)
    assert low == pytest.approx(expected.low, abs=1e-9)
    assert high == pytest.approx(expected.high, abs=1e-9)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_the_rank_correlation_is_spearmans_with_ties_and_gaps():
    rng = np.random.default_rng(5)
    x = rng.integers(0, 6, 200).astype(float)  # many ties
    y = x ** 3 + rng.normal(0, 30, 200)
    x[7], y[11] = np.nan, np.nan
    keep = np.isfinite(x) & np.isfinite(y)
    assert rank_correlation(x, y) == pytest.approx(stats.spearmanr(x[keep], y[keep])[0],
                                                   abs=1e-12)
    assert np.isnan(rank_correlation(np.ones(5), np.arange(5.0)))
    assert np.isnan(rank_correlation([1.0, 2.0], [2.0, 1.0]))


def test_the_summary_of_a_store_names_the_worst_sample_and_the_cause(tmp_path):
    campaign = load_campaign(write_campaign(tmp_path, SCENARIO, samples=20, chunk_size=20))
    kind = RUN_KINDS['scenario']
    rows = kind.run_chunk(campaign, 0, 20)
    ResultStore(str(tmp_path / 'out'), campaign, kind.metrics(campaign)).write_chunk(0, rows)
    report = load_report(str(tmp_path / 'out'))
    text = format_summary(report)
    passed = sum(row['passed'] for row in rows)
    assert 'samples: 20 of 20 done, 20 ran' in text
    assert f'pass rate: {passed}/20 = {100 * passed / 20:.1f} %' in text
    worst = min(rows, key=lambda row: row['margin.peak_error_rad'])
    assert f'at sample {worst["sample"]}: ' in text
    assert report.influence('peak_error_rad')[0][0] == 'fault.supply_factor'
    paths = write_plots(report, str(tmp_path / 'plots'))
    assert [p.rsplit('/', 1)[1] for p in paths] == ['histograms.png', 'scatter.png',
                                                    'fault_map.png']
