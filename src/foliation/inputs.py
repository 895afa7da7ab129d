"""One validation layer for what users give: problem files, path files, trajectory files.

Every input document is checked by frozen pydantic models in strict mode (:class:`Section`
and the leaf types here): no coercion (``"false"`` is not a boolean, ``1.0`` is not an
integer, ``"5"`` is not a number), unknown keys refused with close matches, NaN refused
wherever a number is expected, sizes bounded. :func:`check_document` reports every error of
a document at once (up to :data:`MAX_ERRORS`) as one
:class:`~foliation.errors.InputError` (:class:`~foliation.errors.ProblemFileError`,
:class:`~foliation.errors.PathFileError`) whose ``errors`` carry the file and the key path
of each as data. Nothing here imports pinocchio.
"""

from __future__ import annotations

import ast
import functools
import inspect
import itertools
import linecache
import math
import reprlib
import sys
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, TypeVar

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    WithJsonSchema,
    model_validator,
)
from pydantic_core import PydanticCustomError

from foliation.errors import InputError, close_matches

__all__ = [
    "MAX_ERRORS", "Bit", "Finite", "LayoutEntry", "Name", "NonNegativeFinite", "NonNegativeInt", "Number",
    "PositiveFinite", "PositiveInt", "PositiveNumber", "Probability", "Section", "check_document",
    "either", "fail", "fixed_length", "input_errors", "show", "attribute_docstrings",
]

MAX_ERRORS = 20
"""Errors of one document reported at most (the count of the others is given)."""

M = TypeVar("M", bound=BaseModel)


# -- leaf types ----------------------------------------------------------------------------
def _not_nan(x: float) -> float:
    if math.isnan(x):
        raise PydanticCustomError("nan", "expected a number, got NaN")
    return x


def _finite(x: float) -> float:
    if not math.isfinite(x):
        raise PydanticCustomError("finite", "expected a finite number, got {value}", {"value": show(x)})
    return x


Number = Annotated[float, AfterValidator(_not_nan)]
"""A number (an integer is one too); ``.inf`` allowed, NaN refused."""
Finite = Annotated[float, AfterValidator(_finite)]
"""A finite number."""
PositiveNumber = Annotated[float, Field(gt=0), AfterValidator(_not_nan)]
PositiveFinite = Annotated[float, Field(gt=0), AfterValidator(_finite)]
NonNegativeFinite = Annotated[float, Field(ge=0), AfterValidator(_finite)]
def _probability(x: float) -> float:
    if not 0.0 <= x <= 1.0:
        raise PydanticCustomError("probability", "expected a probability in [0, 1], got {value}",
                                  {"value": show(x)})
    return x


Probability = Annotated[float, AfterValidator(_probability),
                        Field(json_schema_extra={"minimum": 0, "maximum": 1})]
NonNegativeInt = Annotated[int, Field(ge=0)]
PositiveInt = Annotated[int, Field(ge=1)]
Name = Annotated[str, Field(min_length=1)]


def fixed_length(base: Any, n: int, what: str) -> Any:
    """``base`` (a list type) of exactly ``n`` items; else the error "expected ``what``"."""
    def check(v: list) -> list:
        if len(v) != n:
            raise PydanticCustomError("length", "expected {what}, got {value}",
                                      {"what": what, "value": show(v)})
        return v
    return Annotated[base, AfterValidator(check), Field(json_schema_extra={"minItems": n, "maxItems": n})]



def _bit(v: Any) -> bool:
    if isinstance(v, bool) or (type(v) is int and v in (0, 1)):
        return bool(v)
    raise PydanticCustomError("bit", "expected 0, 1, true or false, got {value}", {"value": show(v)})


Bit = Annotated[Any, AfterValidator(_bit),
                WithJsonSchema({"anyOf": [{"type": "boolean"}, {"enum": [0, 1]}]})]
"""A row of a mask: 0, 1, true or false."""


def _shape_tag(v: Any) -> str | None:
    if isinstance(v, list):
        return "<list>"
    if isinstance(v, Mapping):
        return "<mapping>"
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return "<number>"
    if isinstance(v, str):
        return "<string>"
    return None


def either(what: str, **members: Any) -> Any:
    """A union told apart by the shape of the value (list, mapping, number, string), with
    one message naming ``what`` when the value has none of the shapes."""
    tagged = [Annotated[t, Tag(f"<{k}>")] for k, t in members.items()]
    return Annotated[
        typing.Union[tuple(tagged)],  # noqa: UP007 - built from a tuple
        Discriminator(_shape_tag, custom_error_type="shape", custom_error_message=f"expected {what}")]



def fail(error_type: str, message: str, at: tuple[str | int, ...] = (), /,
         **context: Any) -> PydanticCustomError:
    """An error of one of our validators; ``at``: its key path below the validated value."""
    return PydanticCustomError(error_type, message, {**context, "at": at})



# -- sections ------------------------------------------------------------------------------
class Section(BaseModel):
    """A mapping of a problem file: strict types, no unknown key, frozen.

    A key given as ``null`` takes its default unless the field accepts ``None``.

    The docstring under a field is its description (in the JSON Schema), as pydantic's
    ``use_attribute_docstrings`` would make it, read by :func:`attribute_docstrings`. A
    section's validator is built on first use (``defer_build``): a program that reads one
    kind of file does not build the validators of the others."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, populate_by_name=True,
                              defer_build=True, validate_default=False)

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        docs = attribute_docstrings(cls)
        for name, info in cls.__pydantic_fields__.items():
            if info.description is None and name in docs:
                info.description = docs[name]

    @model_validator(mode="before")
    @classmethod
    def _null_is_default(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            return data
        out = {}
        for key, value in data.items():
            field = cls._field_of(key)
            if (value is None and field is not None and not field.is_required()
                    and not _accepts_none(field.annotation)):
                continue
            out[key] = value
        return out

    @classmethod
    def _field_of(cls, key: Any):
        for name, f in cls.model_fields.items():
            if key == (f.alias or name):
                return f
        return None

    @classmethod
    def file_keys(cls) -> list[str]:
        """The keys of this section, as written in files."""
        return [f.alias or name for name, f in cls.model_fields.items()]

    def given(self) -> dict[str, Any]:
        """The keys the file gives, by field name."""
        return {k: getattr(self, k) for k in self.model_fields_set}


def attribute_docstrings(cls: type) -> dict[str, str]:
    """The docstrings of the attributes of class ``cls``: a string literal right after an
    annotated assignment (``name: T = ...``) in the class body, cleaned by
    :func:`inspect.cleandoc`, by attribute name.

    What pydantic's ``use_attribute_docstrings`` reads, found faster: the source of the
    class's module is parsed once for all its classes (a class is found by its qualified
    name; of two of the same name, the last), where pydantic (Python < 3.13) looks for the
    module of every frame of the stack and parses each class apart, about 2 ms per class in
    a process that has imported numpy and pinocchio.
    """
    module = sys.modules.get(cls.__module__)
    file = getattr(module, "__file__", None)
    if not file:
        return {}
    return dict(_module_attribute_docstrings(file).get(cls.__qualname__, {}))


@functools.lru_cache(maxsize=64)
def _module_attribute_docstrings(file: str) -> dict[str, dict[str, str]]:
    """Qualified class name -> its attribute docstrings, for every class of a source file."""
    try:
        tree = ast.parse("".join(linecache.getlines(file)))
    except (SyntaxError, ValueError):
        return {}
    out: dict[str, dict[str, str]] = {}

    def walk(body: list[ast.stmt], prefix: str) -> None:
        for node in body:
            if isinstance(node, ast.ClassDef):
                out[prefix + node.name] = _docstrings_of(node.body)
                walk(node.body, f"{prefix}{node.name}.")
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                walk(node.body, f"{prefix}{node.name}.<locals>.")
            elif isinstance(node, (ast.If, ast.For, ast.While, ast.With, ast.Try)):  # classes defined there
                walk([*node.body, *getattr(node, "orelse", []), *getattr(node, "finalbody", []),
                      *(x for h in getattr(node, "handlers", []) for x in h.body)], prefix)

    walk(tree.body, "")
    return out


def _docstrings_of(body: list[ast.stmt]) -> dict[str, str]:
    """``name: T ...`` followed by a string literal, in a class body."""
    docs = {}
    for node, after in itertools.pairwise(body):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)):
            docs[node.target.id] = inspect.cleandoc(after.value.value)
    return docs


def _accepts_none(annotation: Any) -> bool:
    return annotation is type(None) or type(None) in typing.get_args(annotation)



class LayoutEntry(Section):
    """A joint of the configuration layout of a path or trajectory file."""

    name: str
    type: str | None
    q_offset: NonNegativeInt
    nq: PositiveInt
    nv: PositiveInt


# -- errors --------------------------------------------------------------------------------
_SHOW = reprlib.Repr()
_SHOW.maxstring = 60
_SHOW.maxlist = 8
_SHOW.maxdict = 6
_SHOW.maxother = 60


def show(v: Any) -> str:
    """A value as the user wrote it, shortened (``True`` as ``true``, ``None`` as ``null``)."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        return ".inf" if v == math.inf else "-.inf" if v == -math.inf else repr(v)
    if isinstance(v, (list, tuple)):
        items = [show(x) for x in v[:_SHOW.maxlist]]
        return "[" + ", ".join(items) + (", ..." if len(v) > _SHOW.maxlist else "") + "]"
    if isinstance(v, Mapping):
        return "a mapping {" + ", ".join(repr(str(k)) for k in list(v)[:_SHOW.maxdict]) + "}"
    if isinstance(v, (int, str)):
        return _SHOW.repr(v)
    return f"a {type(v).__name__} {_SHOW.repr(v)}"


_EXPECTED = {
    "float_type": "a number", "int_type": "an integer", "bool_type": "true or false",
    "string_type": "a string", "list_type": "a list", "dict_type": "a mapping",
    "model_type": "a mapping", "model_attributes_type": "a mapping",
}


def _model_at(root: type[BaseModel], loc: Sequence[str | int]) -> type[BaseModel] | None:
    """The section class at a key path (union tags ``<...>`` included), or ``None``."""
    tp: Any = root
    for key in loc:
        tp = _unwrap(tp, key)
        if tp is None:
            return None
    tp = _unwrap(tp, None)
    return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _unwrap(tp: Any, key: str | int | None) -> Any:
    """The type one key below ``tp`` (``key=None``: ``tp`` without Annotated/Optional)."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin is typing.Union or origin is types.UnionType:
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if isinstance(key, str) and key.startswith("<"):
                tagged = [a for a in args if _tag(a) == key]
                return tagged[0] if tagged else None
            models = [a for a in args if isinstance(_unwrap(a, None), type)]
            if len(args) == 1:
                tp = args[0]
            elif models:
                tp = models[0]
            else:
                return tp
        else:
            break
    if key is None:
        return tp
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        field = tp._field_of(key) if issubclass(tp, Section) else tp.model_fields.get(str(key))
        return field.annotation if field is not None else None
    origin = typing.get_origin(tp)
    if origin is list and isinstance(key, int):
        return typing.get_args(tp)[0]
    if origin is dict and isinstance(key, str):
        return typing.get_args(tp)[1]
    return None


def _tag(tp: Any) -> str | None:
    if typing.get_origin(tp) is Annotated:
        for m in typing.get_args(tp)[1:]:
            if isinstance(m, Tag):
                return m.tag
    return None


def _message(err: Mapping[str, Any], root: type[BaseModel]) -> tuple[tuple[str | int, ...], str]:
    """``(key path, message)`` of one pydantic error, union tags dropped from the path."""
    loc = tuple(err["loc"])
    kind, value, ctx = err["type"], err.get("input"), err.get("ctx") or {}
    path = tuple(k for k in loc if not (isinstance(k, str) and k.startswith("<")))
    if kind == "missing":
        return path[:-1], f"missing required key {path[-1]!r}"
    if kind == "extra_forbidden":
        model = _model_at(root, loc[:-1])
        valid = model.file_keys() if model is not None and issubclass(model, Section) else []
        key = str(loc[-1])
        hint = close_matches(key, valid)
        msg = f"unknown key {key!r}"
        if hint:
            msg += f"; did you mean {hint[0]!r}?"
        elif valid:
            msg += f"; valid keys: {', '.join(valid)}"
        return path[:-1], msg
    if kind in _EXPECTED:
        what = _EXPECTED[kind]
        if kind in ("model_type", "model_attributes_type"):
            model = _model_at(root, loc)
            if model is not None and issubclass(model, Section):
                what = f"a mapping with keys among {', '.join(model.file_keys())}"
        return path, f"expected {what}, got {show(value)}"
    if kind == "literal_error":
        expected = str(ctx.get("expected", ""))
        options = [o.strip().strip("'") for o in expected.replace(" or ", ", ").split(",")]
        msg = f"expected one of {', '.join(options)}, got {show(value)}"
        hint = close_matches(str(value), options) if isinstance(value, str) else []
        return path, msg + (f"; did you mean {hint[0]!r}?" if hint else "")
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
              "less_than_equal": "<="}[kind]
        bound = next(iter(ctx.values()))
        return path, f"expected a number {op} {bound:g}, got {show(value)}"
    if kind in ("too_short", "too_long"):
        lo, hi = ctx.get("min_length"), ctx.get("max_length")
        n = ctx.get("actual_length", len(value) if isinstance(value, (list, str, dict)) else "?")
        if kind == "too_short" and ctx.get("min_length") is not None and (hi is None or hi != lo):
            want = f"at least {lo}"
        elif kind == "too_long" and (lo is None or lo != hi):
            want = f"at most {hi}"
        else:
            want = f"{ctx.get('min_length', ctx.get('max_length'))}"
        what = "characters" if isinstance(value, str) else "items"
        if kind == "too_short" and lo == 1:
            return path, f"expected a non-empty {'string' if isinstance(value, str) else 'list'}"
        return path, f"expected {want} {what}, got {n}: {show(value)}"
    if kind == "string_pattern_mismatch":
        return path, f"expected a name without '/', got {show(value)}"
    if kind == "shape":
        return path, f"{err['msg']}, got {show(value)}"
    if kind == "value_error":
        return path, str(ctx.get("error", err["msg"]))
    return (*path, *ctx.get("at", ())), str(err["msg"])



def check_document(model: type[M], doc: Any, source: str | Path | None, error: type[InputError]) -> M:
    """``doc`` checked against ``model``; every error at once.

    Raises:
        InputError: of class ``error``, one entry in ``errors`` per problem (up to
            :data:`MAX_ERRORS`), each naming the file and the key path.
    """
    try:
        return model.model_validate(doc)
    except ValidationError as exc:
        raise input_errors(exc, model, source, error) from None


def input_errors(exc: ValidationError, root: type[BaseModel], source: str | Path | None,
                 error: type[InputError]) -> InputError:
    """The error of a pydantic validation error of ``root``."""
    file = str(source) if source is not None else None
    found: list[InputError] = []
    seen = set()
    for err in exc.errors(include_url=False):
        path, message = _message(err, root)
        if (path, message) in seen:
            continue
        seen.add((path, message))
        found.append(error(message, file=file, key_path=path))
    return error.many(found, MAX_ERRORS)


