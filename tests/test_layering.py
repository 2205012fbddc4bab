"""Imports point down only (DESIGN §2): a module never imports from a layer above its own."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "mvrec"

# Rank of each top-level part of the package; a module may import only lower ranks or its own
# subpackage.  sim and perception are peers and must not import each other.
RANK = {
    "": 0,  # mvrec/__init__.py, errors.py, _checks.py, _config_json.py, _typing.py
    "geometry": 1,
    "data": 2,
    "sim": 3,
    "perception": 3,
    "fusion": 4,
    "tracking": 5,
    "pipelines": 6,
    "eval": 7,
    "cli": 8,
    "__main__": 9,  # mvrec/__main__.py (python -m mvrec): above the CLI it runs
}
BASE_MODULES = {"errors", "_checks", "_config_json", "_typing"}


def _layer_of_module(parts: list[str]) -> str:
    """Layer of a dotted module path inside mvrec (parts after 'mvrec')."""
    if not parts or parts[0] in BASE_MODULES or parts[0] not in RANK:
        return ""  # errors, _checks, _typing, or a name from mvrec/__init__.py
    return parts[0]


def _imports(path: Path, package: Path) -> list[tuple[int, list[str]]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    rel = path.relative_to(package).with_suffix("").parts
    found: list[tuple[int, list[str]]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "mvrec":
                    found.append((node.lineno, alias.name.split(".")[1:]))
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative import: resolve against this module's package
                base = list(rel[: len(rel) - node.level])
                mod = base + (node.module.split(".") if node.module else [])
                found.append((node.lineno, mod))
            elif node.module and node.module.split(".")[0] == "mvrec":
                mod = node.module.split(".")[1:]
                if not mod:  # from mvrec import geometry
                    found.extend((node.lineno, [a.name]) for a in node.names)
                else:
                    found.append((node.lineno, mod))
    return found


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_top_level_part_has_a_rank() -> None:
    parts = {p.relative_to(PACKAGE).parts[0] for p in MODULES if len(p.relative_to(PACKAGE).parts) > 1}
    assert parts <= set(RANK), f"give these subpackages a rank in RANK: {sorted(parts - set(RANK))}"
    top = {p.stem for p in MODULES if len(p.relative_to(PACKAGE).parts) == 1}
    known = BASE_MODULES | {"__init__", "__main__"}
    assert top <= known, f"top-level modules need a layer: {sorted(top - known)}"


def _upward_imports(path: Path, package: Path) -> list[str]:
    rel = list(path.relative_to(package).with_suffix("").parts)
    own = _layer_of_module(rel) if len(rel) > 1 or rel == ["__main__"] else ""
    bad = []
    for lineno, target in _imports(path, package):
        layer = _layer_of_module(target)
        if layer == own:
            continue
        if RANK[layer] >= RANK[own]:
            bad.append(
                f"line {lineno}: mvrec.{'.'.join(target)} from layer {own!r} (rank {RANK[own]}) "
                f"into layer {layer!r} (rank {RANK[layer]})"
            )
    return bad


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_upward_import(path: Path) -> None:
    bad = _upward_imports(path, PACKAGE)
    assert not bad, f"{path.relative_to(PACKAGE)} imports upward: {bad}"


def test_the_checker_catches_upward_and_relative_imports(tmp_path: Path) -> None:
    """The rule itself must be able to fail, for absolute and relative imports alike."""
    (tmp_path / "geometry").mkdir()
    (tmp_path / "sim").mkdir()
    bad_abs = tmp_path / "geometry" / "probe.py"
    bad_abs.write_text("from mvrec.fusion import something\nimport mvrec.data.frame\n")
    bad_rel = tmp_path / "sim" / "probe.py"
    bad_rel.write_text("from ..perception import kuiper\nfrom . import render\nfrom mvrec import data\n")
    assert len(_upward_imports(bad_abs, tmp_path)) == 2
    found = _upward_imports(bad_rel, tmp_path)
    assert len(found) == 1 and "perception" in found[0]


def test_the_segmentation_and_vfh_names_added_on_2026_12_25_are_re_exported():
    # Public names of their modules that the subpackages did not re-export (STYLE §2).
    import mvrec.perception as perception
    import mvrec.pipelines as pipelines

    for pkg, names in (
        (
            perception,
            ["support_clusters", "segment_extent", "NotFloorWarning", "floor_below", "not_floor_warning"],
        ),
        (pipelines, ["OversizedClusterWarning", "BASE_TOLERANCE", "check_standing_on_floor"]),
    ):
        for name in names:
            assert name in pkg.__all__ and hasattr(pkg, name), (pkg.__name__, name)
