"""Suppliers of controllers of the contract (controller/contract.py): a Python object
(base.PythonSupplier), a C library through the ABI header (c_abi, c_native), another process
over ZeroMQ (zmq_link); all implement supplier.Supplier. base.open_controller turns a
``control.controller`` string (or a Python object) into the supplier of one run."""
