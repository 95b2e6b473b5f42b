"""The tree shows the layers (docs/ARCHITECTURE.md): each cdsm_core layer imports only the
layers below it, and nothing in cdsm_core imports ROS.  Read from the source (every import
statement, top-level or inside a function), not from what one run happens to import."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORDER = ['config', 'model', 'runtime', 'control', 'io', 'sim', 'fieldbus', 'study', 'node_parameters', 'reference_docs',
         'cli']   # bottom to top
ROS = ('rclpy', 'rosidl', 'rcl_interfaces', 'sensor_msgs', 'std_msgs', 'geometry_msgs',
       'trajectory_msgs', 'diagnostic_msgs', 'visualization_msgs', 'builtin_interfaces', 'cdsm_ros')


def layer_of(path: Path) -> str:
    rel = path.relative_to(ROOT / 'cdsm_core')
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module)
            if node.module == 'cdsm_core':
                names += [f'cdsm_core.{alias.name}' for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            names.append('.' * node.level + (node.module or ''))
    return names


def modules():
    return sorted(p for p in (ROOT / 'cdsm_core').rglob('*.py') if '__pycache__' not in p.parts)


def test_every_module_sits_in_a_known_layer():
    unknown = {str(p.relative_to(ROOT)) for p in modules() if layer_of(p) not in ORDER + ['__init__']}
    assert not unknown, f'modules outside the layers of docs/ARCHITECTURE.md: {sorted(unknown)}'


def test_each_layer_imports_only_the_layers_below_it():
    wrong = []
    for path in modules():
        layer = layer_of(path)
        if layer == '__init__':
            continue
        for name in imports(path):
            assert not name.startswith('.'), f'{path.relative_to(ROOT)}: relative import {name}'
            parts = name.split('.')
            if parts[0] != 'cdsm_core' or len(parts) == 1:
                continue
            target = parts[1]
            if target in ('load_robot', 'generated_robot', 'robot_from_dict', 'generated_config',
                          'Robot', 'ConfigError'):
                target = 'model'         # the package's own exports
            if ORDER.index(target) > ORDER.index(layer):
                wrong.append(f'{path.relative_to(ROOT)} ({layer}) imports {name} ({target})')
    assert not wrong, '\n'.join(wrong)


def test_nothing_in_cdsm_core_imports_ros():
    wrong = [f'{p.relative_to(ROOT)}: {name}' for p in modules() for name in imports(p)
             if name.split('.')[0] in ROS]
    assert not wrong, wrong
