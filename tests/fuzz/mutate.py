"""The mutation engine: hostile problem files and path files made from valid ones.

A :class:`Mutant` is the bytes of one file and the list of what was done to its base
document. :func:`mutate_problem` and :func:`mutate_path` make one, every choice asked of a
:class:`Chooser`:

* structural mutations of the parsed document, at a key path chosen by a random descent
  from the top: a value replaced by a hostile one (another type, NaN, infinities, integers
  of 400 and 5000 digits, dates, long strings, ragged lists, nested mappings, 5000 levels
  of nesting, YAML tags and aliases), by a neighbour of the same type (a number nudged, a
  name misspelt, a list one item longer) or by another part of the document; a key or
  item deleted; a key misspelt, added misspelt, duplicated (in the text), or replaced by a
  non-string key;
* textual mutations of the rendered file: truncation, non-UTF-8 bytes, NUL and control
  characters, byte-order marks, UTF-16, tabs in the indentation, a second document.

Values that a YAML or JSON writer cannot write (a 5000-digit integer, a duplicate key, a
tag) are :class:`Raw` text, put into the file through placeholders.
"""

from __future__ import annotations

import datetime
import json
import math
import reprlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "PATH_FIXTURES", "Chooser", "DupKey", "Mutant", "RandomChooser", "Raw", "fixed_path_mutants",
    "fixed_problem_mutants", "load_bases",
    "mutate_path", "mutate_problem", "render_json", "render_yaml", "typo",
]

DATA = Path(__file__).resolve().parent.parent / "data" / "fuzz"
PATH_FIXTURES = {"ur5-obstacles": DATA / "ur5-obstacles.path.json",
                 "grasp-ball": DATA / "grasp-ball.path.json"}
"""Bundled example -> a path file solving it (``foliation solve NAME --seed 1``)."""


# -- choices --------------------------------------------------------------------------------
class Chooser:
    """Every choice of the engine: an integer in a range. Smaller integers are the simpler
    choice (what hypothesis shrinks towards)."""

    def integer(self, lo: int, hi: int) -> int:
        raise NotImplementedError

    def choice(self, seq: Sequence[Any]) -> Any:
        return seq[self.integer(0, len(seq) - 1)]

    def chance(self, percent: int) -> bool:
        """True with probability ``percent``/100; shrinks to False."""
        return self.integer(0, 99) >= 100 - percent


class RandomChooser(Chooser):
    """Choices of a seeded :class:`random.Random` (the campaign)."""

    def __init__(self, rng) -> None:
        self.rng = rng

    def integer(self, lo: int, hi: int) -> int:
        return self.rng.randint(lo, hi)


# -- values written as text -------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Raw:
    """Text put as it is into the file, in place of a value or of a key."""

    text: str
    label: str = ""

    def __repr__(self) -> str:
        return self.label or f"`{reprlib.repr(self.text)[1:-1]}`"


@dataclass(frozen=True, eq=False)
class DupKey:
    """A second occurrence of ``key`` in a mapping (written in the text)."""

    key: str

    def __repr__(self) -> str:
        return f"duplicate {self.key!r}"


DIGITS_400 = 10 ** 400
DIGITS_5000 = Raw("1" + "0" * 5000, "a 5000-digit integer")
NEG_DIGITS_5000 = Raw("-" + "9" * 5000, "a negative 5000-digit integer")
DEEP_LISTS = Raw("[" * 5000 + "]" * 5000, "5000 nested lists")


def _bomb() -> str:
    parts = ["&b0 [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]"]
    for k in range(1, 6):
        parts.append(f"&b{k} [" + ", ".join([f"*b{k - 1}"] * 10) + "]")
    return "[" + ", ".join(parts) + "]"


LONG_STRING = "x" * 10_000
SCALARS: list[Any] = [
    "false", "true", "5", "1e-4", "1.0", "nan", ".nan", ".inf", "-1", "0", "", "  ", "null", "~",
    "yes", "off", "None", LONG_STRING, "é漢字🙂", "a\x00b", "\ud800", "../x.urdf", "/", "package://",
    "package://nonexistent/robot.urdf", "package://foliation/scenes/none.urdf", "world",
    "ur5/tool0", "pokeball/root_joint", "placement", "{a: 1}", "[1, 2]", "%s%n{0}", "\t", "a/b/c",
    "ur5/", "/ur5", "\n",
    0, 1, -1, 2, 7, 1.0, 0.5, -0.0, 1e-300, 1e308, -1e308, 2 ** 31, 2 ** 63, 2 ** 64,
    math.nan, math.inf, -math.inf, DIGITS_400, -DIGITS_400,
    True, False, None,
    datetime.date(2001, 1, 1), datetime.datetime(2001, 1, 1, 12, 30),
]
LISTS: list[Any] = [
    [], [1], [1, 2, 3], ["a"], [[1, 2], [3]], [1, [2, 3]], [None], [[[]]], [0.0] * 7,
    [0, 0, 0, 0, 0, 0, 1], [1.0] * 6, [0] * 10_000, [True] * 6, ["="] * 6, [{"name": "x"}],
    [[0] * 6, [0] * 7], [math.nan] * 6, [DIGITS_400] * 6, [{}], [[0, 1], [2, 3]],
]
MAPPINGS: list[Any] = [
    {}, {"a": 1}, {"name": "x"}, {"a": {"b": {"c": []}}}, {1: 2}, {None: 1}, {True: 1},
    {"type": "transformation"}, {"name": "x", "urdf": "y"}, {"": ""}, {"t0": 0, "t1": 1},
    {"step": 0.1, "t": [0], "q": [[0]]},
]
RAW_YAML: list[Raw] = [
    DIGITS_5000, NEG_DIGITS_5000, DEEP_LISTS,
    Raw("{a: " * 5000 + "1" + "}" * 5000, "5000 nested mappings"),
    Raw("[{a: " * 2500 + "1" + "}]" * 2500, "5000 nested lists and mappings"),
    Raw("2001-13-45", "the date 2001-13-45"), Raw("2001-02-30", "the date 2001-02-30"),
    Raw("2001-01-01 25:61:00", "the time 25:61"), Raw("!!float abc"), Raw("!!int abc"),
    Raw("!!bool maybe"), Raw("!!timestamp x"), Raw("!!null x"), Raw("!!str [1]"),
    Raw("!!python/object/apply:os.getcwd []"), Raw("!custom 1"), Raw("*nowhere", "an undefined alias"),
    Raw("&loop [*loop]", "a list containing itself"), Raw("&self {a: *self}", "a mapping containing itself"),
    Raw("!!set {a, b}"), Raw("!!binary aGVsbG8="), Raw("!!binary '%%%'"), Raw("0x1F"), Raw("0o17"),
    Raw("0b101"), Raw("1_000"), Raw("1:30"), Raw("+.inf"), Raw("1e400"), Raw("-1e-400"), Raw(".NaN"),
    Raw("!!float 1e400"), Raw("!!int 0x"), Raw("!!int ''"), Raw("!!float ''"), Raw('"\\ud800"'),
    Raw('"\\x00"'), Raw("!!map [1]"), Raw("!!seq {a: 1}"), Raw("!!omap [a, b]"), Raw("!!pairs [1]"),
    Raw("!!omap [{a: 1}, {a: 2}]"), Raw("{? [a]: 1}", "a mapping with a list key"),
    Raw("{a: 1, a: 2}", "a mapping with a duplicate key"), Raw("[a, b]: c", "a nested implicit key"),
    Raw("<<", "the merge key as a value"), Raw("{<<: 5}", "a merge of a scalar"),
    Raw("{<<: [*nowhere]}", "a merge of an undefined alias"), Raw(_bomb(), "an alias bomb of 10^6 items"),
    Raw("'unterminated", "an unterminated string"), Raw("[1, 2", "an unterminated list"),
    Raw("@reserved", "a reserved indicator"), Raw("`tick"), Raw("|\n", "a block scalar with no content"),
]
RAW_JSON: list[Raw] = [
    DIGITS_5000, NEG_DIGITS_5000, DEEP_LISTS, Raw('{"a":' * 5000 + "1" + "}" * 5000, "5000 nested objects"),
    Raw("9" * 400 + ".5e99999", "a 400-digit number with a huge exponent"), Raw("NaN"), Raw("Infinity"),
    Raw("-Infinity"), Raw("1e400"), Raw("-1e400"), Raw("1e-400"), Raw('"\\ud800"'), Raw('"\\u0000"'),
    Raw("-0"), Raw("1E2"), Raw("0." + "0" * 400 + "1", "a 400-digit fraction"),
    Raw("[1, 2", "an unterminated list"),
    Raw('{"a": 1, "a": 2}', "an object with a duplicate key"),
]
YAML_KEYS = ["1", "null", "true", "1.5", "2001-01-01", "[a, b]", "{a: 1}", ".nan", "~", "''", "!!binary aGk="]
JUNK_KEYS = ["", " ", "x", "Schema", "NAME", "__class__", "$ref", "<<", "0", "models ", "é",
             LONG_STRING[:300]]


# -- documents ------------------------------------------------------------------------------
def load_bases() -> tuple[dict[str, Any], dict[str, Any]]:
    """``(problems, paths)``: the bundled example problems (name -> document) and the path
    fixtures (name of the problem they solve -> document)."""
    from foliation.fileio import load_yaml
    from foliation.problems import bundled_examples

    problems = {name: load_yaml(p.read_text(encoding="utf-8"), p, ValueError)
                for name, p in bundled_examples().items()}
    paths = {name: json.loads(p.read_text(encoding="utf-8")) for name, p in PATH_FIXTURES.items()}
    return problems, paths


class _Doc:
    """A document changed by path copying: containers on a changed path are copied, the
    base document is never changed."""

    def __init__(self, base: Any) -> None:
        self.root = _shallow(base)
        self._owned = {id(self.root)}

    def owned(self, path: tuple) -> Any:
        """The container at ``path``, owned (copied from the base if it was not)."""
        node = self.root
        for key in path:
            child = node[key]
            if isinstance(child, (dict, list)) and id(child) not in self._owned:
                child = _shallow(child)
                node[key] = child
                self._owned.add(id(child))
            node = child
        return node

    def get(self, path: tuple) -> Any:
        node = self.root
        for key in path:
            node = node[key]
        return node

    def set(self, path: tuple, value: Any) -> None:
        if not path:  # a copy: the value may be a constant of this module or a part of the base
            self.root = _shallow(value)
            self._owned = {id(self.root)}
            return
        self.owned(path[:-1])[path[-1]] = value

    def delete(self, path: tuple) -> None:
        del self.owned(path[:-1])[path[-1]]


def _shallow(x: Any) -> Any:
    return dict(x) if isinstance(x, dict) else list(x) if isinstance(x, list) else x


def _where(path: tuple) -> str:
    out = ""
    for k in path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out or "<top>"


_SHOW = reprlib.Repr()
_SHOW.maxstring = 40
_SHOW.maxother = 40
_SHOW.maxlist = 4
_SHOW.maxdict = 3
_SHOW.maxlevel = 2


def show(v: Any) -> str:
    """A short description of a value."""
    if isinstance(v, (Raw, DupKey)):
        return repr(v)
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > 10 ** 30:
        return f"a {len(str(abs(v)))}-digit integer"
    if isinstance(v, str) and len(v) > 100:
        return f"a string of {len(v)} characters"
    if isinstance(v, list) and len(v) > 100:
        return f"a list of {len(v)} items"
    out = _SHOW.repr(v)
    return out if len(out) <= 100 else out[:97] + "..."


# -- choosing where and what ----------------------------------------------------------------
def pick_path(ch: Chooser, doc: Any, descend: int = 75) -> tuple:
    """A key path, by a random descent from the top (deeper with larger ``descend``)."""
    path: tuple = ()
    node = doc
    while isinstance(node, (dict, list)) and node and ch.chance(descend if path else 95):
        keys = list(node) if isinstance(node, dict) else range(len(node))
        key = ch.choice(keys)
        path = (*path, key)
        node = node[key]
    return path


def pick_mapping(ch: Chooser, doc: Any) -> tuple | None:
    """The key path of a mapping: the nearest mapping above a random key path."""
    path = pick_path(ch, doc)
    while True:
        node = _get(doc, path)
        if isinstance(node, dict):
            return path
        if not path:
            return None
        path = path[:-1]


def _get(doc: Any, path: tuple) -> Any:
    for k in path:
        doc = doc[k]
    return doc


def typo(ch: Chooser, s: str) -> str:
    """A misspelling of ``s`` (never ``s`` itself)."""
    if not s:
        return "x"
    i = ch.integer(0, len(s) - 1)
    kind = ch.integer(0, 8)
    if kind == 0 and len(s) > 1:
        out = s[:i] + s[i + 1:]  # a letter dropped
    elif kind == 1 and i + 1 < len(s):
        out = s[:i] + s[i + 1] + s[i] + s[i + 2:]  # two letters swapped
    elif kind == 2:
        out = s[:i] + s[i] + s[i:]  # a letter doubled
    elif kind == 3:
        out = s.upper() if s != s.upper() else s.lower()
    elif kind == 4:
        out = s.replace("_", "-") if "_" in s else s.replace("-", "_") if "-" in s else s + "s"
    elif kind == 5:
        out = s + " "
    elif kind == 6:
        out = s.capitalize() if s != s.capitalize() else s + "_"
    elif kind == 7:
        out = s[:i] + ("x" if s[i] != "x" else "y") + s[i + 1:]
    else:
        out = s + "2"
    return out if out != s else s + "x"


def subvalue(ch: Chooser, doc: Any) -> Any:
    """A part of ``doc`` (to put somewhere else in it)."""
    return _get(doc, pick_path(ch, doc, descend=60))


def neighbour(ch: Chooser, v: Any, doc: Any) -> Any:
    """A value of the same kind as ``v``, or close to it."""
    if isinstance(v, bool):
        return ch.choice([not v, int(v), "true" if v else "false", None])
    if isinstance(v, int):
        big = abs(v) > 10 ** 300
        return ch.choice([v + 1, v - 1, -v, 0, 1e308 if big else float(v), "big" if big else str(v),
                          DIGITS_400, v * 10 ** 6, -1])
    if isinstance(v, float):
        finite = math.isfinite(v)
        return ch.choice([v * (1 + 1e-3), v + 1e-7, -v, v * 1e6, 0.0, math.nan, math.inf, str(v),
                          round(v) if finite else 0, v + 1.0, v * (1 + 1e-9), -math.inf])
    if isinstance(v, str):
        strings = _strings(doc)
        return ch.choice([typo(ch, v), "", ch.choice(strings) if strings else "x", v * 100,
                          v + "\x00", v.upper(), v + "/x", "/" + v, v + " ", " " + v])
    if isinstance(v, list):
        k = ch.integer(0, 9)
        if not v:
            return ch.choice([[0], [[]], [None], {}, [0.0] * 6])
        i = ch.integer(0, len(v) - 1)
        if k == 0:
            return v[:i] + v[i + 1:]  # an item fewer
        if k == 1:
            return [*v[:i + 1], v[i], *v[i + 1:]]  # an item repeated
        if k == 2:
            return v[::-1]
        if k == 3:
            return [*v[:i], [v[i]], *v[i + 1:]]  # one item wrapped in a list
        if k == 4:
            return v[i]
        if k == 5:
            return [v]
        if k == 6:
            return [*v, subvalue(ch, doc)]
        if k == 7:
            j = ch.integer(0, len(v) - 1)
            w = list(v)
            w[i], w[j] = w[j], w[i]
            return w
        if k == 8:
            return v[:i]  # truncated
        return [*v, *v]
    if isinstance(v, dict):
        if not v:
            return ch.choice([[], {"x": 1}, None, ""])
        keys = list(v)
        key = ch.choice(keys)
        return ch.choice([{}, {k: x for k, x in v.items() if k != key}, {**v, typo(ch, str(key)): v[key]},
                          list(v.values()), [v], {key: v[key]}, {key: v}, key])
    if v is None:
        return ch.choice([0, "", [], {}, "null"])
    return None


def _strings(doc: Any, limit: int = 400) -> list[str]:
    """Strings of ``doc`` (keys and values), at most ``limit``."""
    out: list[str] = []
    stack = [doc]
    while stack and len(out) < limit:
        x = stack.pop()
        if isinstance(x, str):
            out.append(x)
        elif isinstance(x, dict):
            out.extend(k for k in x if isinstance(k, str))
            stack.extend(x.values())
        elif isinstance(x, list):
            stack.extend(x[:50])
    return sorted(set(out))


def hostile(ch: Chooser, raws: list[Raw]) -> Any:
    """A value of any type: scalars, lists, mappings, or raw text."""
    group = ch.integer(0, 3)
    if group == 0:
        return ch.choice(SCALARS)
    if group == 1:
        return ch.choice(LISTS)
    if group == 2:
        return ch.choice(MAPPINGS)
    return ch.choice(raws)


# -- the mutant -----------------------------------------------------------------------------
@dataclass
class Mutant:
    """A mutated file: its bytes, its base and what was done to it."""

    kind: str
    """``problem`` or ``path``."""
    base: str
    """The bundled example (problem) or the problem the path file solves."""
    text: bytes
    ops: list[str] = field(default_factory=list)
    """What was done, in order (``models[0].urdf = a 5000-digit integer``)."""
    paths: list[tuple] = field(default_factory=list)
    """Key paths that structural mutations touched."""
    textual: bool = False
    """Whether the rendered text was changed (it may not parse any more)."""

    @property
    def suffix(self) -> str:
        return ".yaml" if self.kind == "problem" else ".json"

    def describe(self) -> str:
        return f"{self.kind} {self.base}: " + "; ".join(self.ops)

    def __repr__(self) -> str:
        return f"Mutant({self.describe()!r}, {len(self.text)} bytes)"


def _structural(ch: Chooser, doc: _Doc, base: Any, raws: list[Raw], yaml_text: bool,
                gentle: bool = False) -> tuple[str, tuple]:
    """One structural mutation of ``doc``; its description and key path. ``gentle``: only
    values replaced by neighbours or other parts of the document, and deletions (files that
    more often pass the typed sections and reach the building of the problem)."""
    op = ch.integer(0, 9)
    if gentle:
        op = 0 if op < 8 else 5
    if op <= 4:  # replace a value
        path = pick_path(ch, doc.root)
        old = doc.get(path)
        how = ch.integer(4 if gentle else 0, 9)
        value = (hostile(ch, raws) if how < 4 else neighbour(ch, old, base) if how < 8
                 else subvalue(ch, base))
        doc.set(path, value)
        return f"{_where(path)} = {show(value)}", path
    if op == 5:  # delete a key or an item
        path = pick_path(ch, doc.root)
        if not path:
            doc.set((), ch.choice([None, {}, [], ""]))
            return "the whole document emptied", ()
        doc.delete(path)
        return f"delete {_where(path)}", path
    at = pick_mapping(ch, doc.root)
    if at is None:
        doc.set((), hostile(ch, raws))
        return "the whole document replaced", ()
    node = doc.owned(at)
    keys = [k for k in node if isinstance(k, str)]
    if op == 6 and keys:  # misspell a key
        key = ch.choice(keys)
        new = typo(ch, key)
        node_items = list(node.items())
        node.clear()
        node.update((new if k == key else k, v) for k, v in node_items)
        return f"{_where((*at, key))} misspelt {new!r}", (*at, key)
    if op == 7:  # add a misspelt or junk key
        key = typo(ch, ch.choice(keys)) if keys and ch.integer(0, 3) else ch.choice(JUNK_KEYS)
        value = node[key] if key in node else hostile(ch, raws) if ch.chance(40) else (
            node[ch.choice(keys)] if keys else 1)
        node[key] = value
        return f"{_where(at)} gains key {show(key)}: {show(value)}", (*at, key)
    if op == 8 and keys:  # a duplicate key, in the text
        key = ch.choice(keys)
        value = node[key] if ch.chance(50) else hostile(ch, raws)
        node[DupKey(key)] = value
        return f"{_where((*at, key))} duplicated ({show(value)})", (*at, key)
    # a key that is not a string
    key_text = ch.choice(YAML_KEYS) if yaml_text else ch.choice(["1", "null", "[1]", '"a" "b"'])
    value = hostile(ch, raws) if ch.chance(50) else 1
    node[Raw(key_text, f"key {key_text}")] = value
    return f"{_where(at)} gains the key {key_text}: {show(value)}", at


def _textual(ch: Chooser, data: bytes, yaml_text: bool) -> tuple[bytes, str]:
    """One change of the bytes of a file."""
    op = ch.integer(0, 11)
    n = len(data)
    i = ch.integer(0, n) if n else 0
    if op == 0:
        return data[:i], f"truncated at byte {i} of {n}"
    if op == 1:
        junk = ch.choice([b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\x80", "é".encode("latin-1"), b"\xfe\xff"])
        return data[:i] + junk + data[i:], f"bytes {junk!r} at {i}"
    if op == 2:
        ctl = ch.choice([b"\x00", b"\x07", b"\x1b", b"\x7f", b"\x0c", "\u2028".encode(), "\ufeff".encode()])
        return data[:i] + ctl + data[i:], f"control character {ctl!r} at {i}"
    if op == 3:
        return b"\xef\xbb\xbf" + data, "UTF-8 byte-order mark"
    if op == 4:
        return data.decode("utf-8", "surrogateescape").encode("utf-16", "surrogatepass"), "encoded in UTF-16"
    if op == 5:
        return data.replace(b"\n  ", b"\n\t", 1), "a tab in the indentation"
    if op == 6:
        sep = b"\n---\n" if yaml_text else b"\n"
        return data + sep + data, "the document twice"
    if op == 7:
        return data.replace(b"\n", b"\r\n"), "CRLF line ends"
    if op == 8 and n:
        j = min(i, n - 1)
        flipped = bytes([data[j] ^ ch.choice([0x80, 0xFF, 0x20, 0x01])])
        return data[:j] + flipped + data[j + 1:], f"byte {j} flipped"
    if op == 9:
        whole = ch.choice([b"", b" \n", b"\n\n", b"null", b"[]", b"{}", b"0", b'""', b"schema: 1",
                           b"---\n...\n", b"\x00", b"\xff\xfe", DEEP_LISTS.text.encode()])
        return whole, f"the whole file {show(whole)}"
    if op == 10:
        pre = ch.choice([b"%YAML 1.3\n---\n", b"%YAML 2.0\n---\n", b"%TAG ! tag:x,2000:\n---\n", b"--- !x\n",
                         b"# comment\n"]) if yaml_text else ch.choice([b" ", b"\n", b"[", b"//\n"])
        return pre + data, f"prefix {pre!r}"
    return data + ch.choice([b"\n]", b"}", b"\n- 1", b",", b"\x00", b"\n..."]), "trailing junk"


def _mutate(ch: Chooser, kind: str, bases: dict[str, Any], render: Callable[[Any], bytes],
            raws: list[Raw]) -> Mutant:
    name = ch.choice(sorted(bases))
    base = bases[name]
    doc = _Doc(base)
    m = Mutant(kind, name, b"")
    gentle = ch.chance(30)
    k = ch.integer(0, 19)
    for _ in range(1 if k < 12 else 2 if k < 17 else 3):
        what, path = _structural(ch, doc, base, raws, kind == "problem", gentle)
        m.ops.append(what)
        m.paths.append(path)
    data = render(doc.root)
    if not gentle and ch.chance(20):
        data, what = _textual(ch, data, kind == "problem")
        m.ops.append(what)
        m.textual = True
    m.text = data
    return m


def mutate_problem(ch: Chooser, bases: dict[str, Any]) -> Mutant:
    """A mutated problem file (YAML) from one of ``bases`` (name -> document)."""
    return _mutate(ch, "problem", bases, render_yaml, RAW_YAML)


def mutate_path(ch: Chooser, bases: dict[str, Any]) -> Mutant:
    """A mutated path file (JSON) from one of ``bases`` (name -> document)."""
    return _mutate(ch, "path", bases, render_json, RAW_JSON)


# -- writing --------------------------------------------------------------------------------
class _Placeholders:
    def __init__(self) -> None:
        self.texts: dict[str, str] = {}

    def token(self, text: str) -> str:
        t = f"FZ{len(self.texts):05d}Z"
        self.texts[t] = text
        return t


def _swap(x: Any, ph: _Placeholders, key_text: Callable[[str], str], json_values: bool) -> Any:
    """``x`` with :class:`Raw` values and keys and :class:`DupKey` keys as placeholders."""
    if isinstance(x, Raw):
        return ph.token(x.text)
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            if isinstance(k, Raw):
                k = ph.token(k.text)
            elif isinstance(k, DupKey):
                k = ph.token(key_text(k.key))
            elif json_values and not isinstance(k, str):
                k = str(k)
            out[k] = _swap(v, ph, key_text, json_values)
        return out
    if isinstance(x, list):
        return [_swap(v, ph, key_text, json_values) for v in x]
    if json_values:
        if isinstance(x, (datetime.date, datetime.datetime)):
            return x.isoformat()
        if isinstance(x, bytes):
            return x.decode("latin-1")
    return x


class _Dumper(yaml.SafeDumper):
    def ignore_aliases(self, data: Any) -> bool:
        return True


def _yaml_key(key: str) -> str:
    return yaml.dump(key, Dumper=_Dumper, allow_unicode=True, width=10 ** 9).removesuffix("\n...\n").strip()


def render_yaml(doc: Any) -> bytes:
    """The YAML text of a mutated document, :class:`Raw` parts written as they are."""
    ph = _Placeholders()
    text = yaml.dump(_swap(doc, ph, _yaml_key, False), Dumper=_Dumper, sort_keys=False,
                     allow_unicode=True, width=10 ** 9, default_flow_style=False)
    for t, raw in ph.texts.items():
        text = text.replace(t, raw)
    return text.encode("utf-8", "surrogatepass")


def render_json(doc: Any) -> bytes:
    """The JSON text of a mutated document (NaN and infinities written as JavaScript does)."""
    ph = _Placeholders()
    text = json.dumps(_swap(doc, ph, json.dumps, True), indent=1)
    for t, raw in ph.texts.items():
        text = text.replace(f'"{t}"', raw)
    return text.encode("utf-8", "surrogatepass")


# -- fixed cases ----------------------------------------------------------------------------
def _fixed(kind: str, base_name: str, base: Any, name: str, edits: list[tuple[tuple, Any]],
           textual: Callable[[bytes], bytes] | None = None) -> Mutant:
    doc = _Doc(base)
    ops = []
    for path, value in edits:
        if value is _DELETE:
            doc.delete(path)
            ops.append(f"delete {_where(path)}")
        elif isinstance(path[-1], DupKey):
            doc.owned(path[:-1])[path[-1]] = value
            ops.append(f"{_where(path[:-1])}.{path[-1].key} duplicated")
        else:
            doc.set(path, value)
            ops.append(f"{_where(path)} = {show(value)}")
    data = (render_yaml if kind == "problem" else render_json)(doc.root)
    if textual is not None:
        data = textual(data)
        ops.append(name)
    return Mutant(kind, base_name, data, ops, [p for p, _ in edits], textual is not None)


_DELETE = object()


def fixed_problem_mutants(problems: dict[str, Any]) -> dict[str, Mutant]:
    """Named hostile problem files (from ``ur5-obstacles`` and ``grasp-ball``), each a case
    of the list the campaign draws from."""
    ur5, ball = problems["ur5-obstacles"], problems["grasp-ball"]
    cases: dict[str, tuple[str, Any, list, Any]] = {
        "schema-string": ("ur5-obstacles", ur5, [(("schema",), "1")], None),
        "schema-date": ("ur5-obstacles", ur5, [(("schema",), datetime.date(2001, 1, 1))], None),
        "initial-400-digits": ("ur5-obstacles", ur5, [(("initial", 0), DIGITS_400)], None),
        "initial-5000-digits": ("ur5-obstacles", ur5, [(("initial", 0), DIGITS_5000)], None),
        "time-limit-5000-digits": ("ur5-obstacles", ur5, [(("planner", "time_limit"), DIGITS_5000)], None),
        "initial-nan": ("ur5-obstacles", ur5, [(("initial", 1), math.nan)], None),
        "goals-ragged": ("ur5-obstacles", ur5, [(("goals",), [[1, 2], [3]])], None),
        "models-null": ("ur5-obstacles", ur5, [(("models",), None)], None),
        "models-5000-nested-lists": ("ur5-obstacles", ur5, [(("models",), DEEP_LISTS)], None),
        "planner-5000-nested-mappings": ("ur5-obstacles", ur5, [(("planner",), RAW_YAML[3])], None),
        "description-invalid-date": ("ur5-obstacles", ur5, [(("description",), Raw("2001-13-45"))], None),
        "tag-int-abc": ("ur5-obstacles", ur5, [(("name",), Raw("!!int abc"))], None),
        "tag-bool-maybe": ("ur5-obstacles", ur5, [(("name",), Raw("!!bool maybe"))], None),
        "tag-float-empty": ("ur5-obstacles", ur5, [(("name",), Raw("!!float ''"))], None),
        "initial-contains-itself": ("ur5-obstacles", ur5, [(("initial",), Raw("&loop [*loop]"))], None),
        "urdf-nul": ("ur5-obstacles", ur5, [(("models", 0, "urdf"), "a\x00b.urdf")], None),
        "urdf-300-characters": ("ur5-obstacles", ur5, [(("models", 0, "urdf"), "x" * 300)], None),
        "urdf-folder": ("ur5-obstacles", ur5, [(("models", 1, "urdf"), "/")], None),
        "duplicate-initial": ("ur5-obstacles", ur5, [(("initial",), None), ((DupKey("initial"),), [0] * 6)],
                              None),
        "misspelt-time-limit": ("ur5-obstacles", ur5, [(("planner", "time_limt"), 1)], None),
        "bounds-inverted": ("ur5-obstacles", ur5, [(("bounds",), {"ur5/elbow_joint": [1, -1]})], None),
        "weights-unknown-joint": ("ur5-obstacles", ur5, [(("weights",), {"nope": [1.0]})], None),
        "graph-state-unknown": ("grasp-ball", ball, [(("graph", "transitions", 0, "to"), "nowhere")], None),
        "graph-states-empty": ("grasp-ball", ball, [(("graph", "states"), [])], None),
        "constraint-frame-unknown": ("grasp-ball", ball, [(("constraints", "grasp", "frame2"), "nope")],
                                     None),
        "constraint-mask-5000-digits": ("grasp-ball", ball, [(("constraints", "placement", "mask", 0),
                                                                DIGITS_5000)], None),
        "project-initial-unknown": ("grasp-ball", ball, [(("project_initial",), "nowhere")], None),
        "goal-state-unknown": ("grasp-ball", ball, [(("goal_state",), "nowhere")], None),
        "bounds-deleted": ("grasp-ball-factory", problems["grasp-ball-factory"], [(("bounds",), _DELETE)],
                           None),
        "factory-deleted": ("ur3-spheres", problems["ur3-spheres"], [(("factory",), _DELETE)], None),
    }
    out = {name: _fixed("problem", b, doc, name, edits, text)
           for name, (b, doc, edits, text) in cases.items()}
    textual: dict[str, Callable[[bytes], bytes]] = {
        "non-utf8": lambda d: d[:40] + b"\xff\xfe" + d[40:],
        "truncated": lambda d: d[:len(d) // 2],
        "empty": lambda d: b"",
        "utf16": lambda d: d.decode().encode("utf-16"),
        "nul-byte": lambda d: d[:10] + b"\x00" + d[10:],
        "two-documents": lambda d: d + b"\n---\n" + d,
        "yaml-2.0": lambda d: b"%YAML 2.0\n---\n" + d,
        "whole-5000-nested-lists": lambda d: DEEP_LISTS.text.encode(),
        "duplicate-key-text": lambda d: d + b"schema: 1\n",
    }
    for name, f in textual.items():
        out[name] = _fixed("problem", "ur5-obstacles", ur5, name, [], f)
    return out


def fixed_path_mutants(paths: dict[str, Any]) -> dict[str, Mutant]:
    """Named hostile path files (from the ``ur5-obstacles`` and ``grasp-ball`` fixtures)."""
    ur5, ball = paths["ur5-obstacles"], paths["grasp-ball"]
    cases: dict[str, tuple[str, Any, list]] = {
        "t0-400-digits": ("ur5-obstacles", ur5, [(("segments", 0, "t0"), DIGITS_400)]),
        "t0-5000-digits": ("ur5-obstacles", ur5, [(("segments", 0, "t0"), DIGITS_5000)]),
        "sample-step-400-digits": ("ur5-obstacles", ur5, [(("samples", "step"), DIGITS_400)]),
        "waypoint-400-digits": ("ur5-obstacles", ur5, [(("waypoints", 1, 0), DIGITS_400)]),
        "waypoint-string": ("ur5-obstacles", ur5, [(("waypoints", 0, 0), "0.2")]),
        "waypoints-5000-nested-lists": ("ur5-obstacles", ur5, [(("waypoints",), DEEP_LISTS)]),
        "waypoints-mapping": ("ur5-obstacles", ur5, [(("waypoints",), {"a": 1})]),
        "waypoints-ragged": ("ur5-obstacles", ur5, [(("waypoints",), [[0.0] * 6, [0.0] * 5])]),
        "layout-ragged-lists": ("ur5-obstacles", ur5, [(("layout",), [[1, 2], [3]])]),
        "layout-name-missing": ("ur5-obstacles", ur5, [(("layout", 0), {"type": "revolute"})]),
        "segments-int": ("ur5-obstacles", ur5, [(("segments",), 5)]),
        "segments-strings": ("ur5-obstacles", ur5, [(("segments",), ["a"] * 23)]),
        "samples-null": ("ur5-obstacles", ur5, [(("samples",), None)]),
        "samples-q-ragged": ("ur5-obstacles", ur5, [(("samples", "q", 0), [0.0])]),
        "segment-waypoints-5000-digits": ("grasp-ball", ball, [(("segments", 0, "waypoints", 1),
                                                                  DIGITS_5000)]),
        "segment-waypoints-400-digits": ("grasp-ball", ball, [(("segments", 0, "waypoints", 1),
                                                                 DIGITS_400)]),
        "segment-transition-unknown": ("grasp-ball", ball, [(("segments", 0, "transition"), "nope")]),
        "segment-transition-list": ("grasp-ball", ball, [(("segments", 0, "transition"), ["grasp-ball"])]),
        "stats-list": ("grasp-ball", ball, [(("stats",), [1, 2])]),
        "stats-transitions-string": ("grasp-ball", ball, [(("stats", "transitions"), "x")]),
        "solved-string": ("ur5-obstacles", ur5, [(("solved",), "false")]),
        "schema-float": ("ur5-obstacles", ur5, [(("schema",), 1.0)]),
        "duplicate-waypoints": ("ur5-obstacles", ur5, [((DupKey("waypoints"),), [])]),
        "nan-literal": ("ur5-obstacles", ur5, [(("length",), Raw("NaN"))]),
        "lone-surrogate": ("ur5-obstacles", ur5, [(("problem",), Raw('"\\ud800"'))]),
    }
    out = {name: _fixed("path", b, doc, name, edits) for name, (b, doc, edits) in cases.items()}
    textual: dict[str, Callable[[bytes], bytes]] = {
        "non-utf8": lambda d: d[:40] + b"\xff\xfe" + d[40:],
        "truncated": lambda d: d[:len(d) // 2],
        "empty": lambda d: b"",
        "whole-5000-nested-lists": lambda d: DEEP_LISTS.text.encode(),
        "bom": lambda d: b"\xef\xbb\xbf" + d,
    }
    for name, f in textual.items():
        out[name] = _fixed("path", "ur5-obstacles", ur5, name, [], f)
    return out
