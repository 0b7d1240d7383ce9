import os

# The suite measures compilation as a fresh machine pays it (CI): no persistent compilation cache,
# unless the developer asks for one (DYNELASTICA_CACHE=folder). Read when dynelastica starts JAX.
os.environ.setdefault("DYNELASTICA_CACHE", "off")

import jax

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
