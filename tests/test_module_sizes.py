"""Every module of protocol, presenter and authoring is at most MAX_LINES lines: one concept per module,
split by concept before it grows past a reader's view of it."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("protocol", "presenter", "authoring")
MAX_LINES = 400

# Modules allowed over the limit, each with why (none: keep it so; an entry must say why, and the list
# may only shrink).
OVER_THE_LIMIT: dict[str, str] = {}


def line_count(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def module_sizes(root: Path, packages: tuple[str, ...]) -> dict[str, int]:
    """Lines per module, by its path relative to `root` (with / between folders)."""
    return {
        path.relative_to(root).as_posix(): line_count(path)
        for package in packages
        for path in sorted((root / package).rglob("*.py"))
    }


def test_every_module_is_at_most_the_limit() -> None:
    sizes = module_sizes(ROOT, PACKAGES)
    assert len(sizes) > 100, "found too few modules"
    over = {path: lines for path, lines in sizes.items() if lines > MAX_LINES and path not in OVER_THE_LIMIT}
    assert over == {}, f"modules over {MAX_LINES} lines (split them by concept): {over}"


def test_the_allowed_list_names_only_modules_still_over_the_limit() -> None:
    sizes = module_sizes(ROOT, PACKAGES)
    stale = sorted(path for path in OVER_THE_LIMIT if sizes.get(path, 0) <= MAX_LINES)
    assert stale == [], f"no longer over {MAX_LINES} lines (or gone): remove from OVER_THE_LIMIT: {stale}"


def test_size_check_counts_lines(tmp_path: Path) -> None:
    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    (tmp_path / "pkg" / "sub" / "big.py").write_text("x = 1\n" * (MAX_LINES + 1), encoding="utf-8")
    (tmp_path / "pkg" / "small.py").write_text('"""Small."""\n', encoding="utf-8")
    assert module_sizes(tmp_path, ("pkg",)) == {"pkg/small.py": 1, "pkg/sub/big.py": MAX_LINES + 1}
