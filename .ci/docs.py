#!/usr/bin/env python3
"""The commands and code of README.md and docs/*.md, run as written.

- Every fenced block opened with ```sh runnable is run by bash (set -euo pipefail) in a fresh
  temporary folder, with the release build of `rigidity` first on PATH (the program that
  `cargo install --path models` installs). Blocks opened with plain ```sh are long or install
  something (the main job, the test command itself) and are not run here.
- Every fenced block opened with ```python runnable is run by the Python of the virtual
  environment python/test.sh made (target/pyenv, the package installed) in a fresh temporary
  folder, the same `rigidity` first on PATH.
- Every fenced ```rust block of the README that names an example file in the sentence after it
  ("(`models/examples/dsl.rs`") must be consecutive lines of that file, verbatim up to a common
  indent; the example is run and the line the README says it prints must be in its output.
"""
import json
import os
import re
import subprocess
import sys
import tempfile
import textwrap

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def blocks(text, opener):
    """The fenced blocks whose opening line is exactly `opener`, with the text after each."""
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        if lines[i].rstrip() == opener:
            j = i + 1
            while lines[j].rstrip() != "```":
                j += 1
            out.append(("\n".join(lines[i + 1 : j]) + "\n", "\n".join(lines[j + 1 : j + 6])))
            i = j
        i += 1
    return out


def is_part_of(block, code):
    """Whether the block's lines are consecutive lines of the file, up to a common indent."""
    want = textwrap.dedent(block).strip("\n").splitlines()
    lines = code.splitlines()
    for i in range(len(lines) - len(want) + 1):
        if textwrap.dedent("\n".join(lines[i : i + len(want)])).splitlines() == want:
            return True
    return False


PYTHON = os.path.join(ROOT, "target", "pyenv", "bin", "python")


def run_shell_blocks(path, env):
    text = open(path).read()
    runs = [(b, ["bash", "-c", "set -euo pipefail\n" + b]) for b, _ in blocks(text, "```sh runnable")]
    runs += [(b, [PYTHON, "-c", b]) for b, _ in blocks(text, "```python runnable")]
    n = 0
    for body, command in runs:
        with tempfile.TemporaryDirectory() as d:
            r = subprocess.run(command, cwd=d, env=env, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"{os.path.relpath(path, ROOT)}: this block failed (exit {r.returncode}):\n"
                     f"{body}\n--- stderr ---\n{r.stderr}")
        n += 1
    return n


def check_rust_blocks(path, exe):
    text = open(path).read()
    n = 0
    for body, after in blocks(text, "```rust"):
        m = re.search(r"\(`((?:core|models)/examples/(\w+)\.rs)`", after)
        if not m:
            continue
        file, name = m.group(1), m.group(2)
        if not is_part_of(body, open(os.path.join(ROOT, file)).read()):
            sys.exit(f"{os.path.relpath(path, ROOT)}: the rust block before `{file}` is not that "
                     f"file's code")
        r = subprocess.run([exe[name]], cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"example {name} failed:\n{r.stderr}")
        printed = re.search(r"prints\s+`([^`]+)`", after)
        if printed and printed.group(1) not in r.stdout:
            sys.exit(f"{os.path.relpath(path, ROOT)} says example {name} prints "
                     f"`{printed.group(1)}`; it printed:\n{r.stdout}")
        n += 1
    return n


def executables():
    """The `rigidity` binary and the example programs as `cargo test --release --workspace` builds
    them (the same features, so nothing is compiled again after the tests): name -> path."""
    out = subprocess.run(["cargo", "test", "--release", "--workspace", "--no-run",
                          "--message-format=json"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    found = {}
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable") \
                and not msg["profile"]["test"]:
            found[msg["target"]["name"]] = msg["executable"]
    return found


def main():
    exe = executables()
    bindir = tempfile.mkdtemp()
    os.symlink(exe["rigidity"], os.path.join(bindir, "rigidity"))
    env = dict(os.environ)
    env["PATH"] = bindir + os.pathsep + env["PATH"]
    docs = [os.path.join(ROOT, "README.md")] + sorted(
        os.path.join(ROOT, "docs", f) for f in os.listdir(os.path.join(ROOT, "docs"))
        if f.endswith(".md"))
    shell = sum(run_shell_blocks(p, env) for p in docs)
    rust = check_rust_blocks(os.path.join(ROOT, "README.md"), exe)
    print(f"docs: {shell} runnable shell and Python blocks and {rust} example programs ran as "
          f"written")


if __name__ == "__main__":
    main()
