"""The samples of a campaign: sample i's values depend on the seed and i alone.

Sample ``i`` is grid point ``i // samples`` (the grid's names in file order, the last
one varying fastest) and the ``i``-th draw of the distributions, from its own random
generator, ``numpy.random.default_rng([seed, i])``, each name drawn in file order. No
draw depends on another sample, so the same campaign and seed give the same samples
whatever the number of workers, the chunking or which samples a resumed run still
has to do.
"""

from typing import Dict, List

import numpy as np

from .campaign_file import Campaign, Distribution

__all__ = ['sample_values', 'samples']


def _draw(distribution: Distribution, rng: np.random.Generator) -> object:
    if distribution.kind == 'uniform':
        return float(rng.uniform(*distribution.values))
    if distribution.kind == 'normal':
        return float(rng.normal(*distribution.values))
    return distribution.values[int(rng.integers(len(distribution.values)))]


def sample_values(campaign: Campaign, index: int) -> Dict[str, object]:
    """Return sample ``index``'s value of every varied name (as drawn: factors if relative).

    :raises IndexError: ``index`` outside [0, ``campaign.total``).
    """
    if not 0 <= index < campaign.total:
        raise IndexError(f'sample {index}: the campaign has {campaign.total} samples')
    values = {}
    point = index // campaign.samples
    for name in reversed(tuple(campaign.grid)):
        grid_values = campaign.grid[name].values
        point, position = divmod(point, len(grid_values))
        values[name] = grid_values[position]
    values = {name: values[name] for name in campaign.grid}
    rng = np.random.default_rng([campaign.seed, index])
    for name, distribution in campaign.vary.items():
        values[name] = _draw(distribution, rng)
    return values


def samples(campaign: Campaign, start: int, end: int) -> List[Dict[str, object]]:
    """Return the values of samples ``start`` to ``end`` (excluded)."""
    return [sample_values(campaign, index) for index in range(start, end)]
