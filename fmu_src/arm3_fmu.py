"""pythonfmu entry script of Arm3.fmu; the slave itself lives in ``arm3_fmu_slave``.

pythonfmu 0.7's wrapper re-executes this file in the module's globals on every
fmi2Instantiate and then decrefs that borrowed globals dict once. Appending ``globals()``
to a list held by another module adds the reference it takes away, so 1000 instantiations
do not free the dict under the interpreter. Keep this file tiny: it is recompiled each time.
"""

from arm3_fmu_slave import KEEPALIVE, Arm3  # noqa: F401  (the wrapper looks Arm3 up here)

KEEPALIVE.append(globals())
