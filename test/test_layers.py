"""The package's layering (docs/method.md): imports run down the layers, never in a circle."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / 'rpm_ros'
# lowest first; a module may import its own layer and those below it
LAYERS = [
    ('base', {'errors', 'config', 'files', 'progress', 'stage_times', 'topics', 'node_config',
              'node_params', 'in_order', 'native'}),
    ('radar', {'radar'}),
    ('poses and grid', {'poses', 'grid'}),
    ('sar', {'sar'}),
    ('occupancy and imaging baselines', {'occupancy', 'baselines'}),
    ('methods', {'methods', 'mapper_state'}),
    ('evaluation', {'evaluation'}),
    ('io', {'io'}),
    ('offline, fan-out, simulator', {'offline', 'fanout', 'sim'}),
    ('nodes', {'nodes'}),
    ('cli', {'cli'}),
]


def _imports() -> dict[str, set[str]]:
    """Return each rpm_ros module's rpm_ros imports, those inside functions too."""
    out = {}
    for path in ROOT.rglob('*.py'):
        parts = path.relative_to(ROOT.parent).with_suffix('').parts
        name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or '').startswith('rpm_ros'):
                found |= {node.module} | {f'{node.module}.{a.name}' for a in node.names}
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names if a.name.startswith('rpm_ros')}
        out[name] = found
    return {m: {i for i in imps if i in out and i != m} for m, imps in out.items()}


def _layer(module: str) -> int | None:
    top = module.split('.')[1] if '.' in module else None
    return next((k for k, (_, names) in enumerate(LAYERS) if top in names), None)


def test_every_module_belongs_to_a_layer():
    assert [m for m in _imports() if m != 'rpm_ros' and _layer(m) is None] == []


def test_no_module_imports_a_layer_above_its_own():
    upward = [
        f'{m} ({LAYERS[_layer(m)][0]}) imports {d} ({LAYERS[_layer(d)][0]})'
        for m, deps in _imports().items()
        for d in deps
        if 'rpm_ros' not in (m, d) and _layer(d) > _layer(m)
    ]
    assert upward == []


def test_no_modules_import_each_other_in_a_circle():
    graph = _imports()
    done, circles = set(), []

    def visit(module, path):
        if module in path:
            circles.append(path[path.index(module):] + [module])
            return
        if module in done:
            return
        for dep in sorted(graph[module]):
            visit(dep, path + [module])
        done.add(module)

    for module in sorted(graph):
        visit(module, [])
    assert circles == []
