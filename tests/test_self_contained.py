"""A clone stands on its own: no file of the repository names a path outside it on the machine it
was developed on (the workplace's shared folder beside the checkout, or its work tree; `OUTSIDE`).
A benchmark's default `--home` was such a path, a state folder of the development machine that a
user's clone does not have."""

from __future__ import annotations

import subprocess
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
OUTSIDE = ("../" + "shared", "/" + "work/")
"""Written in two parts, so that this file does not name them itself."""
SKIPPED_FOLDERS = {".git", ".venv", ".vehicle_assets", "__pycache__", ".pytest_cache"}
TEXT_SUFFIXES = {".py", ".md", ".toml", ".yaml", ".yml", ".ipynb", ".csv", ".json", ".txt", ""}


def _files() -> list[Path]:
    """The repository's tracked files (git), else every text file under it outside the skipped
    folders (a copy without git)."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z"], cwd=REPOSITORY, capture_output=True, check=True
        ).stdout.decode()
        return [REPOSITORY / name for name in listed.split("\0") if name]
    except (OSError, subprocess.CalledProcessError):
        return [
            path
            for path in REPOSITORY.rglob("*")
            if path.is_file()
            and not SKIPPED_FOLDERS & set(path.relative_to(REPOSITORY).parts)
            and not any(part.endswith(".egg-info") for part in path.parts)
            and path.suffix in TEXT_SUFFIXES
        ]


def test_no_file_names_a_path_outside_the_repository():
    files = _files()
    assert len(files) > 100, f"only {len(files)} files found under {REPOSITORY}"
    found = []
    for path in files:
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError):
            continue  # binary files; a file deleted from the working tree
        for number, line in enumerate(text.splitlines(), start=1):
            found += [f"{path.relative_to(REPOSITORY)}:{number}: {p}" for p in OUTSIDE if p in line]
    assert not found, "paths outside the repository:\n" + "\n".join(found)
