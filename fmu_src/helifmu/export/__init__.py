"""``helifmu-export``: any pythonfmu ``Fmi2Slave`` exported as an FMI 2.0 Co-Simulation FMU
on the project's C runtime (``runtime.h`` + ``python.h`` + ``slave.h``): ``slave.py`` reads
and checks the slave, ``fmu.py`` writes the FMU, ``adapter.py`` drives the slave inside it,
``cli.py`` is the command.

Nothing is imported here: the FMU bundles this package and loads only ``adapter.py``.
"""
