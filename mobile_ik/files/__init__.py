"""The file layer: every file format read and written in one module of this package.

=====================  ================================================================
module                 format
=====================  ================================================================
:mod:`.problem_toml`   the problem file (TOML), from one :data:`SCHEMA`; file keys in errors
:mod:`.result_json`    the result file (JSON, ``mobile_ik.result/2``; ``/1`` still loads)
:mod:`.path`           the ``[path]`` table and the path result file (``mobile_ik.path/1``)
:mod:`.reach_json`     the reachability map (``mobile_ik.reach/1``)
:mod:`.rows`           the batch files: targets and starts (CSV, ``.npy``) in, JSON lines and
                       Parquet out
:mod:`.motions`        a motion file by its suffix: :mod:`.motion_csv`, :mod:`.motion_json`
                       (``mobile_ik.motion/1``), :mod:`.ros2_yaml` (ROS 2 messages)
``_common``            shared: file size limits, the bounded JSON reader, the whole-file
                       writer, typed field access, the unknown-key error
=====================  ================================================================

Nothing below this layer imports it; the persistence methods of :class:`~mobile_ik.Result`
and :class:`~mobile_ik.PathResult` are thin wrappers that import it when called.  Limits
(:data:`FILE_CAPS`, :data:`mobile_ik.problem.SIZE_CAPS`, :data:`mobile_ik.settings.MAX_ITERATIONS`)
are checked on every load, so that no file makes a command allocate or run without bound.
This module only re-exports.
"""

from ._common import FILE_CAPS, unknown_key
from .path import (
    PATH_FORMAT,
    PATH_KEYS,
    PATH_RESULT_KEYS,
    load_any_result,
    load_path_problem,
    load_path_result,
    path_from_table,
    path_result_from_dict,
    path_result_json,
    path_result_to_dict,
    save_path_result,
)
from .problem_toml import (
    SCHEMA,
    Entry,
    file_key,
    load_problem,
    located,
    problem_from_tables,
    problem_tables,
    settings_from_table,
)
from .result_json import (
    RESULT_FORMAT,
    RESULT_KEYS,
    clearance_from_dict,
    load_result,
    result_from_dict,
    result_json,
    result_to_dict,
    save_result,
)

__all__ = [
    "FILE_CAPS",
    "PATH_FORMAT",
    "PATH_KEYS",
    "PATH_RESULT_KEYS",
    "RESULT_FORMAT",
    "RESULT_KEYS",
    "SCHEMA",
    "Entry",
    "clearance_from_dict",
    "file_key",
    "load_any_result",
    "load_path_problem",
    "load_path_result",
    "load_problem",
    "load_result",
    "located",
    "path_from_table",
    "path_result_from_dict",
    "path_result_json",
    "path_result_to_dict",
    "problem_from_tables",
    "problem_tables",
    "result_from_dict",
    "result_json",
    "result_to_dict",
    "save_path_result",
    "save_result",
    "settings_from_table",
    "unknown_key",
]
