"""The package root: its names, imported when first used, are the models' own."""

import subprocess
import sys

import eha_ros
from eha_ros import FirstOrderModel, make_model, MODEL_NAMES, SecondOrderModel


def test_model_names_are_the_classes_names_in_order():
    assert MODEL_NAMES == (FirstOrderModel.name, SecondOrderModel.name)
    for name in MODEL_NAMES:
        assert make_model(name).name == name


def test_every_exported_name_resolves():
    for name in eha_ros.__all__:
        assert getattr(eha_ros, name) is not None


def test_importing_the_package_loads_no_kernel():
    code = ('import sys, eha_ros; '
            'print(sorted(m for m in sys.modules if m == "numba" or m.startswith("eha_ros.")))')
    loaded = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            check=True).stdout
    assert loaded.strip() == '[]'
