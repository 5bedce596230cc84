"""The one place where robotadapt sets JAX up: 64-bit mode on.

Every number of robotadapt is float64 (the thesis's estimates drift over 10^5 samples and
the oracles are compared to 1e-12), so the library needs ``jax_enable_x64``. Each
subpackage that creates JAX arrays (and :mod:`robotadapt.sam`) imports this module first
thing, so the mode is on before any robotadapt array exists, while ``import robotadapt``
alone, the command line's ``--help``, ``--version`` and ``list`` import no JAX at all.

This changes JAX's global configuration for the whole process, for the user's own arrays
too: ``jnp.ones(3)`` is float64 once any robotadapt module that uses JAX has been imported.
It is announced in the package docstring and the README. Setting it back to 32 bits after
that is not supported: robotadapt's results would silently lose precision.
"""

import jax

jax.config.update("jax_enable_x64", True)
