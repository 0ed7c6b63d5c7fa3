"""IHRA pedestrian headform impactor model: explicit FE vinyl skin on a rigid core."""

from headform.kernel_cache import clear_stale_kernel_cache

clear_stale_kernel_cache()
