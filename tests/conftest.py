import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

# rtref chooses a working libLLVM when imported; it must come before any drjit import.
import rtref  # noqa: E402, F401
