# rtref chooses a working libLLVM when imported; it must come before any drjit import.
import rtref  # noqa: F401
