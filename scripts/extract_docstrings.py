#!/usr/bin/python3
"""Extracts the C++ documentation of selected declarations into a header of string constants.

The Python bindings (python/src/) take their docstrings from these constants, so the header
comments in include/cranelab/ are the one source of the documentation of both languages. CMake runs
this script at build time; a selected declaration that is missing, ambiguous or undocumented fails
the build, so the docstrings cannot drift silently from the headers.

Spec file (python/docstrings.spec), one entry per line, fields separated by '|':

    KEY | HEADER | DECLARATION

KEY is the C++ identifier of the constant (cranelab::python::doc::KEY). HEADER is relative to the
include directory (include/cranelab). DECLARATION is either '@file', the leading comment block of
the header, or the start of the declaration's code on its line (leading blanks ignored, e.g.
'void mass_matrix('), which must match exactly one line of the header; 'SCOPE >> DECLARATION' takes
the first match of DECLARATION after the single line matching SCOPE (e.g. 'struct
SimulationResult >> std::string reason;'; the separator is ' >> ' with its blanks). '#' starts a comment line.

The text of a declaration is the block of '//' lines directly above it (no blank line between),
followed by the trailing '//' comment of its first line, if any. Each '//' line loses the '//' and
one blank, so indentation inside the block is kept.

Usage: extract_docstrings.py --spec SPEC --include-dir DIR --output HEADER
       extract_docstrings.py --spec SPEC --include-dir DIR --print KEY
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass


class SpecError(Exception):
    """A spec entry that cannot be resolved against the headers."""


@dataclass(frozen=True)
class Entry:
    key: str
    header: str
    declaration: str
    text: str


def split_comment(line: str) -> tuple[str, str | None]:
    """(code, trailing comment text or None) of one header line."""
    pos = line.find("//")
    if pos < 0:
        return line, None
    return line[:pos], line[pos + 2:]


def comment_text(raw: str) -> str:
    """The text of a '//' comment: one leading blank removed, trailing blanks dropped."""
    raw = raw.rstrip()
    return raw[1:] if raw.startswith(" ") else raw


def file_comment(lines: list[str]) -> list[str]:
    block = []
    for line in lines:
        stripped = line.strip()
        if not stripped.startswith("//"):
            break
        block.append(comment_text(stripped[2:]))
    while block and not block[-1]:
        block.pop()
    return block


def find_declaration(lines: list[str], pattern: str, start: int = 0, first: bool = False) -> list[int]:
    hits = []
    for i in range(start, len(lines)):
        code, _ = split_comment(lines[i])
        if code.strip().startswith(pattern):
            hits.append(i)
            if first:
                break
    return hits


def declaration_comment(lines: list[str], index: int) -> list[str]:
    block = []
    i = index - 1
    while i >= 0 and lines[i].strip().startswith("//"):
        block.append(comment_text(lines[i].strip()[2:]))
        i -= 1
    block.reverse()
    _, trailing = split_comment(lines[index])
    if trailing is not None and trailing.strip():
        block.append(trailing.strip())
    return block


def resolve(include_dir: str, key: str, header: str, declaration: str) -> Entry:
    path = os.path.join(include_dir, header)
    where = f"{path}: {key}"
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise SpecError(f"{where}: cannot read the header: {e.strerror}") from None
    if declaration == "@file":
        block = file_comment(lines)
        if not block:
            raise SpecError(f"{where}: the header has no leading comment block")
        return Entry(key, header, declaration, "\n".join(block))
    start = 0
    pattern = declaration
    if " >> " in declaration:
        scope, pattern = (part.strip() for part in declaration.split(" >> ", 1))
        scopes = find_declaration(lines, scope)
        if len(scopes) != 1:
            raise SpecError(f"{where}: scope '{scope}' matches {len(scopes)} lines; it must match exactly one")
        start = scopes[0] + 1
        hits = find_declaration(lines, pattern, start, first=True)
    else:
        hits = find_declaration(lines, pattern)
    if not hits:
        raise SpecError(f"{where}: declaration '{declaration}' not found (was it renamed or removed? "
                        "update python/docstrings.spec and the bindings)")
    if len(hits) > 1:
        numbers = ", ".join(str(h + 1) for h in hits)
        raise SpecError(f"{where}: declaration '{pattern}' matches lines {numbers}; make it unique "
                        "(or use 'SCOPE >> DECLARATION')")
    block = declaration_comment(lines, hits[0])
    if not block or not any(b.strip() for b in block):
        raise SpecError(f"{path}:{hits[0] + 1}: {key}: declaration '{pattern}' has no comment (write one in "
                        "the header: it is the docstring)")
    return Entry(key, header, declaration, "\n".join(block))


def read_spec(path: str) -> list[tuple[int, str, str, str]]:
    rows = []
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, start=1):
            stripped = line.strip()
            if not stripped or stripped.startswith("#"):
                continue
            fields = [x.strip() for x in stripped.split("|")]
            if len(fields) != 3 or not all(fields):
                raise SpecError(f"{path}:{number}: expected 'KEY | HEADER | DECLARATION', got '{stripped}'")
            if not fields[0].isidentifier():
                raise SpecError(f"{path}:{number}: key '{fields[0]}' is not a C++ identifier")
            rows.append((number, *fields))
    return rows


def extract(spec: str, include_dir: str) -> list[Entry]:
    entries, seen, errors = [], {}, []
    for number, key, header, declaration in read_spec(spec):
        if key in seen:
            errors.append(f"{spec}:{number}: key '{key}' repeats line {seen[key]}")
            continue
        seen[key] = number
        try:
            entries.append(resolve(include_dir, key, header, declaration))
        except SpecError as e:
            errors.append(str(e))
    if errors:
        raise SpecError("\n".join(errors))
    return entries


def c_string(text: str) -> str:
    out = ['"']
    for ch in text:
        if ch == "\\":
            out.append("\\\\")
        elif ch == '"':
            out.append('\\"')
        elif ch == "\n":
            out.append('\\n"\n    "')
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 0x20:
            out.append(f"\\{ord(ch):03o}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def render(entries: list[Entry]) -> str:
    lines = [
        "// Generated by scripts/extract_docstrings.py from include/cranelab/ (python/docstrings.spec).",
        "// Do not edit: change the comments in the headers.",
        "#pragma once",
        "",
        "namespace cranelab::python::doc {",
        "",
    ]
    for e in entries:
        lines.append(f"// {e.header}: {e.declaration}")
        lines.append(f"inline constexpr char {e.key}[] =\n    {c_string(e.text)};")
    lines += [
        "",
        "struct Entry {",
        "  const char* key;",
        "  const char* header;",
        "  const char* declaration;",
        "  const char* text;",
        "};",
        "",
        "// Every constant above, for the module's _docstrings table (tests compare it with the headers).",
        "inline constexpr Entry kAll[] = {",
    ]
    for e in entries:
        lines.append(f"    {{{c_string(e.key)}, {c_string(e.header)}, {c_string(e.declaration)}, {e.key}}},")
    lines += ["};", "", "}  // namespace cranelab::python::doc", ""]
    return "\n".join(lines)


def write_atomically(path: str, contents: str) -> None:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.tmp.{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(contents)
    os.replace(tmp, path)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spec", required=True)
    parser.add_argument("--include-dir", required=True)
    out = parser.add_mutually_exclusive_group(required=True)
    out.add_argument("--output", help="header to write")
    out.add_argument("--print", metavar="KEY", help="print the text of one entry")
    args = parser.parse_args(argv)
    try:
        entries = extract(args.spec, args.include_dir)
    except (SpecError, OSError) as e:
        if args.output and os.path.exists(args.output):
            os.remove(args.output)  # no stale header for the build to fall back on
        print(f"extract_docstrings: error: {e}", file=sys.stderr)
        return 1
    if args.print:
        for e in entries:
            if e.key == args.print:
                print(e.text)
                return 0
        print(f"extract_docstrings: error: no entry '{args.print}' in {args.spec}", file=sys.stderr)
        return 1
    write_atomically(args.output, render(entries))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
