"""Every Markdown link of every tracked .md file resolves.

The files are those of `git ls-files '*.md'`. A link is an inline link or image, `[text](target)`
or `![alt](target)`, or an autolink `<https://...>`, outside code fences and code spans. A
relative target must name a tracked file or a folder that holds one (a link to an untracked file
would be broken in every fresh clone), and its `#anchor`, or a bare `#anchor` in the same file,
must be one of the headings of the Markdown file it points into, slugged as GitHub does
(lower case, punctuation but `-` and `_` dropped, spaces to `-`, repeats numbered `-1`, `-2`).
External `http(s)` links are checked for syntax only (a scheme, a host, no spaces): the test
needs no network.

Nothing is excluded. The one kind of link that could need it, a generated report folder's link to
a file that a run writes (docs/report/REPORT.md's figures and data), resolves here because
docs/report is committed whole, the files the run wrote beside the text; a report written into
out/ or target/ is not tracked and so not read. A report folder committed without its figures
would fail this test, which is the point: its links would be broken for every reader.

Run with pytest, or as a script: `python3 tests/python/test_links.py`."""

import pathlib
import re
import subprocess
import sys
import urllib.parse

ROOT = pathlib.Path(__file__).resolve().parents[2]

FENCE = re.compile(r"^\s{0,3}(`{3,}|~{3,})")
HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1")
INLINE_LINK = re.compile(r"!?\[((?:[^\[\]]|\[[^\[\]]*\])*)\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")
AUTOLINK = re.compile(r"<(https?://[^>\s]+)>")


def tracked(pattern=None):
    """The tracked files (relative paths), all or those matching a git pathspec."""
    args = ["git", "ls-files", "-z"] + ([pattern] if pattern else [])
    out = subprocess.run(args, cwd=ROOT, capture_output=True, check=True).stdout
    return [p for p in out.decode().split("\0") if p]


def prose_lines(text):
    """(line number, line) of the lines outside code fences."""
    fence = None
    for number, line in enumerate(text.splitlines(), 1):
        m = FENCE.match(line)
        if m:
            marker = m.group(1)
            if fence is None:
                fence = marker[0] * len(marker)
            elif marker.startswith(fence):
                fence = None
            continue
        if fence is None:
            yield number, line


def slug(heading):
    """GitHub's anchor of a heading's text."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # links keep their text
    text = text.replace("`", "").lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(text):
    """Every heading anchor of a Markdown text."""
    seen = {}
    result = set()
    for _, line in prose_lines(text):
        m = HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        result.add(base if n == 0 else f"{base}-{n}")
    return result


def links(text):
    """(line number, target) of every link of a Markdown text."""
    for number, line in prose_lines(text):
        line = CODE_SPAN.sub("", line)
        for m in INLINE_LINK.finditer(line):
            yield number, m.group(2)
        for m in AUTOLINK.finditer(line):
            yield number, m.group(1)


def external_ok(target):
    """An http(s) link with a host and no spaces."""
    u = urllib.parse.urlsplit(target)
    return u.scheme in ("http", "https") and bool(u.netloc) and " " not in target


def broken_links(files=None, read=None):
    """Every link that does not resolve, as 'file:line: target: why'."""
    files = tracked("*.md") if files is None else files
    read = read or (lambda p: (ROOT / p).read_text(encoding="utf-8"))
    repo_files = set(tracked())
    repo_dirs = {str(pathlib.PurePosixPath(f).parent) for f in repo_files}
    repo_dirs |= {str(p) for f in repo_files for p in pathlib.PurePosixPath(f).parents}
    anchor_cache = {}

    def anchors_of(path):
        if path not in anchor_cache:
            anchor_cache[path] = anchors(read(path))
        return anchor_cache[path]

    problems = []
    for md in files:
        here = pathlib.PurePosixPath(md).parent
        for number, target in links(read(md)):
            where = f"{md}:{number}: {target}"
            if not target:
                problems.append(f"{where}: empty target")
                continue
            scheme = urllib.parse.urlsplit(target).scheme
            if scheme in ("http", "https"):
                if not external_ok(target):
                    problems.append(f"{where}: not a well-formed URL")
                continue
            if scheme == "mailto":
                if "@" not in target:
                    problems.append(f"{where}: not a mail address")
                continue
            if scheme:
                problems.append(f"{where}: unknown scheme {scheme}")
                continue
            path, _, anchor = target.partition("#")
            path = urllib.parse.unquote(path)
            if path.startswith("/"):
                problems.append(f"{where}: absolute path")
                continue
            if path:
                resolved = pathlib.PurePosixPath(
                    *_normalise((here / path).parts))
                rel = str(resolved)
                if rel.startswith(".."):
                    problems.append(f"{where}: outside the repository")
                    continue
                if rel not in repo_files and rel.rstrip("/") not in repo_dirs:
                    problems.append(f"{where}: no tracked file or folder {rel}")
                    continue
            else:
                rel = md
            if anchor:
                if not rel.endswith(".md"):
                    problems.append(f"{where}: anchor into a file that is not Markdown")
                elif anchor not in anchors_of(rel):
                    problems.append(f"{where}: no heading #{anchor} in {rel}")
    return problems


def _normalise(parts):
    """Resolve '.' and '..' in path parts without touching the file system."""
    out = []
    for part in parts:
        if part in ("", "."):
            continue
        if part == "..":
            if out and out[-1] != "..":
                out.pop()
            else:
                out.append("..")
        else:
            out.append(part)
    return out or ["."]


def test_there_are_markdown_files_with_links():
    files = tracked("*.md")
    assert "README.md" in files
    total = sum(1 for f in files for _ in links((ROOT / f).read_text(encoding="utf-8")))
    assert total > 50, total


def test_every_markdown_link_resolves():
    problems = broken_links()
    assert not problems, "\n".join(problems)


def test_a_broken_link_is_found():
    """The checker itself: each kind of broken link is reported, the good ones are not."""
    texts = {
        "a.md": "# Title\n\n## The `x` section (FMI 2.0)\n\n```sh\n# not a heading\n[x](nowhere.md)\n```\n"
        "[ok](#title) [ok](#the-x-section-fmi-20) [ok](b/c.md#deep) [ok](https://example.org/x)\n"
        "[bad](#missing) [bad](b/none.md) [bad](b/c.md#nope) [bad](https:///no-host) `[x](nowhere.md)`\n"
        "![bad](../outside.png) [bad](/abs.md)\n",
        "b/c.md": "# Deep\n\n[ok](../a.md#title) [ok](../b)\n",
    }
    real_tracked = tracked

    def fake_tracked(pattern=None):
        return list(texts) if pattern is None else [f for f in texts if f.endswith(".md")]

    globals()["tracked"] = fake_tracked
    try:
        problems = broken_links(files=list(texts), read=lambda p: texts[p])
    finally:
        globals()["tracked"] = real_tracked
    targets = sorted(p.split(": ")[1] for p in problems)
    assert targets == sorted(["#missing", "b/none.md", "b/c.md#nope", "https:///no-host", "../outside.png",
                              "/abs.md"]), problems


if __name__ == "__main__":
    found = broken_links()
    print("\n".join(found) or "every link resolves")
    sys.exit(1 if found else 0)
