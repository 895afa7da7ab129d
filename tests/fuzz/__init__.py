"""Fuzzing of foliation's input files: hostile problem files (YAML) and path files (JSON).

* :mod:`fuzz.mutate`: the mutation engine. It starts from valid documents (the bundled
  example problems and the path files under ``tests/data/fuzz/``) and changes them: any
  value at any key path replaced by a value of another type, keys deleted, misspelt,
  duplicated or made non-strings, deep nesting, non-UTF-8 bytes, truncation. Every choice
  goes through a :class:`~fuzz.mutate.Chooser`, so the same engine is driven by hypothesis
  (tests, shrinking) and by a seeded :class:`random.Random` (the long campaign,
  ``benchmarks/fuzz_inputs.py``).
* :mod:`fuzz.strategies`: the hypothesis strategies.
* :mod:`fuzz.oracle`: runs a mutated file through ``load_problem``/``build``,
  ``read_path_file``/``check_path`` and the command line, and reports what breaks the
  contract: an exception other than :class:`~foliation.errors.FoliationError`, an exit code
  outside {0, 1, 2}, a traceback on stderr, an error message that does not name its file,
  a problem-file error without a key path where the document has one.

The path files under ``tests/data/fuzz/`` were written by ``foliation solve`` (see
:func:`fuzz.oracle.make_path_fixtures`, which writes them again).
"""
