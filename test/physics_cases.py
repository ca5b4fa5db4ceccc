"""Inputs shared by the physics tests: the paper's test case and small run helpers."""

import math

from eha_ros import make_model

PAPER_COMMAND_RAD = math.radians(20.0)


def paper_load(t):
    """Return the paper's Fig. 4 load [N*m]: 10*sin(2*pi*2*(t - 0.5)) from 0.5 s on."""
    return 10.0 * math.sin(2.0 * math.pi * 2.0 * (t - 0.5)) if t >= 0.5 else 0.0


def run_paper_case(model_name, params, dt, duration_s=1.5):
    """Return the angles [rad] after each step of the paper's test case."""
    model = make_model(model_name, params, dt)
    return [model.step(PAPER_COMMAND_RAD, paper_load(k * dt)).angle
            for k in range(int(round(duration_s / dt)))]


def run_constant(model, command_rad, load_nm, duration_s):
    """Step ``model`` with constant inputs; return copies of the state after each step."""
    return [model.step(command_rad, load_nm).copy()
            for _ in range(int(round(duration_s / model.dt)))]
