"""Print the console scripts setup.py declares, one per line (CI checks colcon installed each)."""
import re
from pathlib import Path

text = Path(__file__).resolve().parents[1].joinpath("setup.py").read_text()
block = text.split('"console_scripts": [', 1)[1].split("]", 1)[0]
for name in re.findall(r'"([\w\-]+)\s*=', block):
    print(name)
