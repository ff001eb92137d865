"""The layout's rules (docs/architecture.md): imports run one way between the stages, one flat public
namespace, and ``import cko`` loads no fabrication library."""

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import cko

ROOT = Path(cko.__file__).resolve().parent
#: The stages and what each may import besides itself and the shared modules: data flows one way, and
#: the simulation sits beside fabrication (after design), neither importing the other.
ALLOWED = {"model": set(), "design": {"model"}, "simulation": {"model", "design"},
           "fabrication": {"model", "design"}, "pipeline": {"model", "design", "simulation", "fabrication", "bench"}}
STAGES = list(ALLOWED)
#: Besides the stages: the benchmarks, which use every stage and which only the CLI (pipeline) runs.
TOOLS = {"bench": "pipeline"}
SHARED = {"errors", "tolerances", "inputs", "files", "check", "status", "__init__"}


def _imports(path):
    """Absolute names of the cko modules ``path`` imports (relative imports resolved)."""
    module = path.relative_to(ROOT.parent).with_suffix("").parts
    package = module[:-1] if module[-1] != "__init__" else module[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                name = ".".join(base + ((node.module,) if node.module else ()))
                names = [name] if node.module else [f"{name}.{a.name}" for a in node.names]
            else:
                names = [node.module or ""]
            out.update(n for n in names if n == "cko" or n.startswith("cko."))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("cko."))
    return out


def _stage(module):
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_every_module_lives_in_a_stage_or_is_shared():
    loose = sorted(p.stem for p in ROOT.glob("*.py") if p.stem not in SHARED | {"__main__"})
    assert loose == []
    folders = sorted(p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists())
    assert folders == sorted(STAGES + ["bench"])


@pytest.mark.parametrize("stage", STAGES)
def test_imports_run_one_way(stage):
    allowed = ALLOWED[stage] | {stage}
    wrong = []
    for path in sorted((ROOT / stage).rglob("*.py")):
        for target in _imports(path):
            s = _stage(target)
            if (s in STAGES or s in TOOLS) and s not in allowed:
                wrong.append(f"{path.relative_to(ROOT)} imports {target}")
    assert wrong == []


def test_shared_modules_import_no_stage():
    wrong = [f"{name}.py imports {t}" for name in sorted(SHARED - {"__init__"}) if (ROOT / f"{name}.py").exists()
             for t in _imports(ROOT / f"{name}.py") if _stage(t) in STAGES]
    assert wrong == []


def test_one_flat_namespace_of_functions_not_modules():
    for name in ("solve", "analyze_unit", "fabricate", "fabricate_design", "crease_pattern", "write_dxf",
                 "write_fold", "write_solid", "make_solid", "compression_path", "load_catalogs"):
        value = getattr(cko, name)
        assert inspect.isfunction(value), name
    from cko import fabricate

    assert fabricate is cko.fabrication.fabricate.fabricate
    assert set(cko.__all__) <= set(dir(cko))
    with pytest.raises(AttributeError):
        cko.no_such_name


def test_import_cko_loads_no_fabrication_library():
    code = ("import sys, cko; cko.solve; cko.analyze_unit; "
            "print(sorted(m for m in ('matplotlib', 'ezdxf', 'trimesh', 'manifold3d', 'shapely', 'snakemake') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
