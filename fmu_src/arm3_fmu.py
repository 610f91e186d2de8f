"""pythonfmu entry script of Arm3.fmu; the slave itself lives in ``arm3_fmu_slave``.

pythonfmu 0.7's wrapper re-executes this file in the module's globals on every
fmi2Instantiate and then decrefs that borrowed globals dict once; appending ``globals()``
to ``KEEPALIVE`` gives that reference back (see ``arm3_fmu_workarounds``). Keep this
file tiny: it is recompiled each time.
"""

from arm3_fmu_slave import Arm3  # noqa: F401  (the wrapper looks Arm3 up here)
from arm3_fmu_workarounds import KEEPALIVE

KEEPALIVE.append(globals())
