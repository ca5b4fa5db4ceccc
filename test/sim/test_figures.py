"""eha_ros.sim.figures: the PNGs of eha_sim (a run, the inertia sweep, Fig. 4) are real images."""

import math
import os

from eha_ros import make_model
from eha_ros.sim.figures import FAULT_CASES, fault_effects, fig4, INERTIAS_KG_M2, plot_run
from eha_ros.sim.profiles import parse_profile
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import simulate
from matplotlib.image import imread
import numpy as np
import pytest
from sim_cli_process import eha_sim

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def assert_drawn_png(path, min_width=800):
    """Check ``path`` is a PNG of a drawn figure: signature, size, not blank."""
    with open(path, 'rb') as stream:
        assert stream.read(8) == PNG_SIGNATURE
    assert os.path.getsize(path) > 20_000
    image = imread(path)
    assert image.ndim == 3 and image.shape[1] >= min_width and image.shape[0] >= 600
    gray = image[..., :3].mean(axis=2)
    # Mostly white background, with a real share of drawn (dark or coloured) pixels.
    drawn = np.mean(gray < 0.9)
    assert 0.01 < drawn < 0.5
    assert np.std(gray) > 0.05


def test_run_plot(tmp_path):
    run = eha_sim('--scenario', 'paper_fig4', '--plot', 'run.png', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert_drawn_png(tmp_path / 'run.png')


def test_plot_run_in_process(tmp_path):
    result = simulate(make_model('second_order'), parse_profile('step:10deg'),
                      parse_profile('const:2'), 0.3)
    plot_run(result, tmp_path / 'second.png', title='second order, 10 deg step')
    assert_drawn_png(tmp_path / 'second.png')


def test_inertia_sweep_figure(tmp_path):
    run = eha_sim('--figure', 'inertia_sweep', '--plot', 'sweep.png', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert_drawn_png(tmp_path / 'sweep.png')
    # One summary line per inertia, with a finite difference in deg.
    lines = [line for line in run.stdout.splitlines() if line.startswith('J = ')]
    assert [float(line.split()[2]) for line in lines] == list(INERTIAS_KG_M2)
    assert all(math.isfinite(float(line.split()[-2])) for line in lines)


def test_fig4_figure(tmp_path):
    run = eha_sim('--figure', 'fig4', '--plot', 'fig4.png', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert_drawn_png(tmp_path / 'fig4.png')


def test_fig4_returns_both_presets_and_models(tmp_path):
    case = load_scenario('paper_fig4')
    results = fig4(tmp_path / 'fig4.png', case)
    assert sorted(results) == [(p, m) for p in ('irreversible', 'reversible')
                               for m in ('first_order', 'second_order')]
    assert all(r.steps == 1500 for r in results.values())


@pytest.mark.parametrize('figure', ['inertia_sweep', 'fig4'])
def test_figure_takes_the_case_from_the_options(tmp_path, figure):
    run = eha_sim('--figure', figure, '--duration', 0.1, '--plot', 'short.png', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert_drawn_png(tmp_path / 'short.png')


def test_faults_figure_shows_every_fault_beside_the_healthy_run(tmp_path):
    differences = fault_effects(str(tmp_path / 'faults.png'))
    assert_drawn_png(tmp_path / 'faults.png', min_width=1500)
    assert list(differences) == list(FAULT_CASES)
    # Every fault changes the paper case's angle (the sensor noise least: 0.3 deg rms).
    assert all(value > math.radians(0.05) for value in differences.values()), differences
    assert differences['runaway +1'] == pytest.approx(math.radians(10.0), rel=0.1)
