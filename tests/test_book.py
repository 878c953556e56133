"""The book's build helpers that need no solve: the source archive and its note."""

import subprocess
import tarfile

from legmodel import book


def test_the_source_archive_names_the_commit_it_was_made_from(tmp_path):
    out = book.source_archive(tmp_path / "vendor", tmp_path / "source.md")
    head = subprocess.run(["git", "log", "-1", "--format=%h"], cwd=book.ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    assert f"commit `{head} (" in (tmp_path / "source.md").read_text()
    with tarfile.open(out) as tar:
        assert "legmodel/legmodel/book.py" in tar.getnames()
