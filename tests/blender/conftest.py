import sys
from pathlib import Path

# tests/blender/blender_helpers.py is imported by the test modules as a plain module
sys.path.insert(0, str(Path(__file__).parent))
