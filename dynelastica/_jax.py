"""JAX as dynelastica uses it: float64 on (``jax_enable_x64``). Imported by every module that builds
arrays (through ``_custom_types``) and before any public name is loaded (``dynelastica.__getattr__``).
"""

import jax

jax.config.update("jax_enable_x64", True)
