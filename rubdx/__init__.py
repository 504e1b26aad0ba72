"""rubdx: blade-casing rub-impact diagnosis from casing vibration acceleration.

This package holds what every stage shares: the class table, the dataset layout and the command
line. The stages themselves live in the top-level packages ``datagen`` (simulators and dataset
generation), ``features`` (hand-crafted features) and ``models`` (classifiers).
"""
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rubdx")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"
