"""Nothing committed carries a path of one machine: records name runs by repository-relative path or
by run id (``run:<id>``), docs name the shared folder as ``../shared``."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("vpush_lib", "notebooks", "tests", "book", "data", "bench", "README.md", "Makefile")
#: An absolute path into a machine's own folders (not a URL, not inside a relative path).
MACHINE_PATH = re.compile(r"(?<![\w.~:/-])/(?:" + "|".join(("work", "root", "home", "Users", "tmp", "mnt")) + r")/")


def _committed_text_files() -> list[Path]:
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--", *SCANNED], capture_output=True,
                         check=True).stdout.decode()
    files = []
    for name in filter(None, out.split("\0")):
        path = ROOT / name
        if path.is_file() and path.suffix not in (".zip", ".pkl", ".parquet", ".npz", ".png", ".so"):
            files.append(path)
    return files


def test_the_scan_finds_a_machine_path():
    assert MACHINE_PATH.search('"policy": "' + "/work" + '/runs/eval/model.zip"')
    assert MACHINE_PATH.search("init_from " + "/home" + "/me/runs/a")
    assert not MACHINE_PATH.search("data/runs/a/model.zip and https://example.org/home/x and ../shared/paper")


def test_no_committed_file_carries_an_absolute_machine_path():
    files = _committed_text_files()
    assert len(files) > 100
    hits = []
    for path in files:
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        for i, line in enumerate(text.splitlines(), 1):
            if MACHINE_PATH.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()[:120]}")
    assert not hits, "absolute machine paths in committed files:\n" + "\n".join(hits[:40])
