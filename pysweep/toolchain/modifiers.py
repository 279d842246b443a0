"""Element modifications written ``k(unit = "1") = v`` made readable by the pinned front end.

``extends Base(k(unit = "1") = v)`` is the ordinary Modelica way to change an inherited
parameter's unit and binding at once, and every tool reads it the same, except rumoca 0.10.2:
it drops the whole modification (binding and attributes, silently; tested in
``tests/toolchain/test_modifiers.py``). It does keep the equivalent pair of modifications of two
different attributes, ``k = v, k(unit = "1")``. So the library is written in the merged form, and
before the front end reads a file, ``split_merged_modifiers`` rewrites each merged modification
inside an ``extends`` clause into the pair, with the same meaning (``final`` and ``each`` stay
on the binding). Nothing else of the text changes, and the number of lines stays the same, so the
front end's line numbers still point into the original file.
"""
from __future__ import annotations

import re

_EXTENDS = re.compile(r"\bextends\s+[A-Za-z_][\w.]*\s*\(")
_ARGUMENT = re.compile(r"^(?P<prefix>(?:(?:each|final)\s+)*)(?P<name>[A-Za-z_]\w*)\s*\($", re.S)


def _skip(text: str, i: int) -> int:
    """Index just past a string literal or comment starting at ``i`` (else ``i``)."""
    if text.startswith('"', i):
        j = i + 1
        while j < len(text) and text[j] != '"':
            j += 2 if text[j] == "\\" else 1
        return j + 1
    if text.startswith("//", i):
        j = text.find("\n", i)
        return len(text) if j < 0 else j
    if text.startswith("/*", i):
        j = text.find("*/", i + 2)
        return len(text) if j < 0 else j + 2
    return i


def _closing(text: str, i: int) -> int:
    """Index of the parenthesis closing the one opened just before ``i`` (len(text) if none)."""
    depth = 1
    while i < len(text):
        j = _skip(text, i)
        if j != i:
            i = j
            continue
        if text[i] == "(":
            depth += 1
        elif text[i] == ")":
            depth -= 1
            if depth == 0:
                return i
        i += 1
    return len(text)


def _top_level_commas(text: str) -> list[int]:
    commas, depth, i = [], 0, 0
    while i < len(text):
        j = _skip(text, i)
        if j != i:
            i = j
            continue
        if text[i] in "([{":
            depth += 1
        elif text[i] in ")]}":
            depth -= 1
        elif text[i] == "," and depth == 0:
            commas.append(i)
        i += 1
    return commas


def _split_argument(arg: str) -> str:
    """``final k(a = 1) = v`` -> ``final k = v, k(a = 1)``; any other argument unchanged."""
    start = 0
    while start < len(arg):
        after = start + 1 if arg[start].isspace() else _skip(arg, start)
        if after == start:
            break
        start = after
    lead, body = arg[:start], arg[start:]
    open_at = body.find("(")
    head = _ARGUMENT.match(body[:open_at + 1]) if open_at >= 0 else None
    if not head:
        return arg
    close = _closing(body, open_at + 1)
    binding = re.match(r"\s*=(?!=)", body[close + 1:])
    if close >= len(body) or not binding:
        return arg
    attrs = body[open_at + 1:close]
    value = body[close + 1 + binding.end():]
    trailing = value[len(value.rstrip()):]
    name = head.group("name")
    return f"{lead}{head.group('prefix')}{name} ={value.rstrip()}, {name}({attrs}){trailing}"


def split_merged_modifiers(text: str) -> str:
    """The Modelica ``text`` with every merged modification ``k(attrs) = v`` in an ``extends``
    clause written as ``k = v, k(attrs)`` (see the module docstring); the same line count."""
    out, i = [], 0
    while True:
        m = _EXTENDS.search(text, i)
        while m and _inside_comment_or_string(text, m.start()):
            m = _EXTENDS.search(text, m.end())
        if not m:
            out.append(text[i:])
            return "".join(out)
        close = _closing(text, m.end())
        body = text[m.end():close]
        bounds = [-1, *_top_level_commas(body), len(body)]
        args = [body[a + 1:b] for a, b in zip(bounds, bounds[1:])]
        out.append(text[i:m.end()] + ",".join(_split_argument(a) for a in args))
        i = close


def _inside_comment_or_string(text: str, pos: int) -> bool:
    i = 0
    while i < pos:
        j = _skip(text, i)
        if j != i:
            if j > pos:
                return True
            i = j
        else:
            i += 1
    return False
