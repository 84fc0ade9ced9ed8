"""Minimal shim: all metadata lives in setup.cfg (colcon's ament_python build calls setup.py)."""

from setuptools import setup

setup()
