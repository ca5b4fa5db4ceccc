"""The range of a model's time step, in a module without imports.

``limits`` applies it to a model; a command line checks a rate option against it
without loading the model's kernels.
"""

__all__ = ['MAX_RATE_HZ', 'MAX_STEP_S', 'MIN_STEP_S']

MAX_RATE_HZ = 100_000.0
MIN_STEP_S = 1.0 / MAX_RATE_HZ  # 1e-5, exactly the double 1e-5
MAX_STEP_S = 1.0
