"""Print the console scripts setup.py declares, one per line (CI checks colcon installed each)."""
import ast
from pathlib import Path
import sys

tree = ast.parse(Path(__file__).resolve().parents[1].joinpath('setup.py').read_text())
call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'setup')
entry = next(k.value for k in call.keywords if k.arg == 'entry_points')
scripts = ast.literal_eval(entry)['console_scripts']
if not scripts:
    sys.exit('setup.py declares no console_scripts')
for line in scripts:
    print(line.split('=', 1)[0].strip())
