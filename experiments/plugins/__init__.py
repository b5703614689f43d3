"""Suppliers of controllers of the contract (controller/contract.py): a Python object, a C
library through the ABI header, another process over ZeroMQ. :func:`open_controller` turns a
``control.controller`` string (or a Python object) into a :class:`Supplier` for one run."""

from experiments.plugins.base import Supplier, make_spec, open_controller

__all__ = ["Supplier", "make_spec", "open_controller"]
