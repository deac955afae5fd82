"""Task logic as small functions on frozen parameters: references, reward terms, termination,
resets (the numba kernels write only the output arrays their docstrings name)."""
