"""qdfleet from Python: your evaluation function as a fleet worker, an embedded run, checkpoints.

A task evaluated in Python is an *external* task: the config declares its shape
(``task { name: "..." external { genotype_dim: ... descriptor_lower: ... } }``), so a
``qd-master`` runs it with nothing but the config, and hands its work units to the workers
that serve it. The function takes a whole work unit at once::

    def evaluate(genotypes):            # float32 array, one row a candidate
        ...
        return fitness, descriptors, valid   # shapes (n,), (n, descriptor_dim), (n,)

A function with a second required parameter (or one named ``seeds``) also gets each
candidate's episode seed (int64, (n,)), from which a stochastic task draws all its randomness; a task with ``episode_length > 0``
returns a fourth array, the steps each candidate's episode ran.

* ``serve(evaluate, task=..., lcm_url=...)`` is a worker process (qd-worker's leases,
  heartbeats, HMAC and wire guard) that serves the task to any master.
* ``run(config, evaluate)`` runs an experiment in this process (qd-run) and returns its
  archive as numpy arrays.
* ``read_checkpoint(path)`` reads any checkpoint.pb into numpy arrays (or a pandas frame).

Options are those of qd-worker and qd-run, as keywords: ``threads=4`` is ``--threads 4``,
``key_file="k"`` is ``--key-file k``, ``quiet=True`` is ``--quiet``, a list repeats the option.
Bad input raises ``ConfigError`` (a ValueError) naming the problem, an output directory or
checkpoint that cannot be written ``OutputError`` (an OSError); ``python3 -m qdfleet`` runs
the same as programs with qd-run's and qd-worker's exit codes (2: bad input).
"""

import inspect
import os
import tempfile

from ._qdfleet import ConfigError, OutputError, TASK_ABI_VERSION
from . import _qdfleet

__all__ = ["serve", "run", "read_checkpoint", "ConfigError", "OutputError", "RunError", "TASK_ABI_VERSION"]


class RunError(RuntimeError):
    """A program ended with a non-zero exit code; its messages went to stderr."""

    def __init__(self, program, code):
        super().__init__(f"{program} ended with exit code {code} (its messages above say why)")
        self.program = program
        self.exit_code = code


def _options(options):
    """qd-* command-line options from keywords: foo_bar=v -> --foo-bar v."""
    args = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            args.append(flag)
        elif isinstance(value, (list, tuple)):
            for item in value:
                args += [flag, str(item)]
        else:
            args += [flag, str(value)]
    return args


def _takes_seeds(evaluate):
    """Whether evaluate gets the episode seeds: it has a second required positional
    parameter, or a second one named seeds. (*args alone: genotypes only.)"""
    if not callable(evaluate):
        raise ConfigError(f"evaluate must be callable, got {type(evaluate).__name__}")
    try:
        params = list(inspect.signature(evaluate).parameters.values())
    except (TypeError, ValueError):  # a builtin without a signature: genotypes only
        return False
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    required = [p for p in positional if p.default is p.empty]
    if len(required) > 2 or (not positional and not any(p.kind == p.VAR_POSITIONAL for p in params)):
        raise ConfigError("evaluate must take (genotypes) or (genotypes, seeds)")
    return len(required) == 2 or (len(positional) >= 2 and positional[1].name == "seeds")


def _task_key(task):
    if not isinstance(task, str) or not task:
        raise ConfigError("task: the external task's name, or name@version, as in the config")
    return task if "@" in task else task + "@1"


class _Registered:
    """evaluate as the evaluator of `key` in this process, for the duration of a with-block."""

    def __init__(self, key, evaluate):
        self.key, self.evaluate = key, evaluate

    def __enter__(self):
        _qdfleet.register_function(self.key, self.evaluate, _takes_seeds(self.evaluate))
        return self

    def __exit__(self, *exc):
        _qdfleet.unregister_function(self.key)
        return False


def _sets(value):
    if value is None:
        return []
    return list(value) if isinstance(value, (list, tuple)) else [value]


def serve_program(evaluate, task, config, sets, worker_args):
    """serve() with qd-worker's arguments as a list; returns its exit code."""
    if config is not None:
        key = _qdfleet.config_task_key(os.fspath(config), sets)
        if task is not None and _task_key(task) != key:
            raise ConfigError(f"task '{_task_key(task)}' is not the config's task '{key}'")
    elif sets:
        raise ConfigError("serve: set= (--set) overlays the config; give config= too")
    elif task is not None:
        key = _task_key(task)
    else:
        raise ConfigError("serve: name the task (task='name' or 'name@version') or give the run's config")
    with _Registered(key, evaluate):
        if config is not None:
            _qdfleet.check_config_task(os.fspath(config), sets)
        return _qdfleet.worker_program(["qd-worker"] + list(worker_args))


def _values(args, flag):
    """The values of every `flag VALUE` and `flag=VALUE` in a list of arguments, in order."""
    values, i = [], 0
    while i < len(args):
        if args[i] == flag and i + 1 < len(args):
            values.append(args[i + 1])
            i += 2
            continue
        if args[i].startswith(flag + "="):
            values.append(args[i][len(flag) + 1:])
        i += 1
    return values


def run_program(config_path, evaluate, run_args):
    """run() with qd-run's arguments (after CONFIG, which may be None with --resume) as a
    list: (exit code, output directory)."""
    args = list(run_args)
    argv = ["qd-run"] + ([config_path] if config_path is not None else []) + args
    if evaluate is None:
        return _qdfleet.run_program(argv)
    if config_path is not None:
        key = _qdfleet.config_task_key(config_path, _values(args, "--set"))
    elif _values(args, "--resume"):
        key = _qdfleet.read_checkpoint(_values(args, "--resume")[-1])["task"]
    else:
        raise ConfigError("run: give the config (or resume=CHECKPOINT)")
    with _Registered(key, evaluate):
        return _qdfleet.run_program(argv)


def serve(evaluate, task=None, *, config=None, set=(), **options):
    """Serves evaluate as a fleet worker until SIGINT/SIGTERM (or the run's end with
    exit_on_done=True) and returns qd-worker's exit code.

    task: the external task's name (version "1") or "name@version". Or give config, the run's
    config file (with set: its --set fragments), to take the task from it and check evaluate
    on 4 genotypes before joining the fleet (ConfigError when it returns the wrong shapes).
    options: qd-worker's (lcm_url, threads, id, prefix, key_file, exit_on_done, quiet,
    unit_timeout, plugin, ...).
    """
    return serve_program(evaluate, task, config, _sets(set), _options(options))


def run(config=None, evaluate=None, *, set=(), **options):
    """Runs an experiment in this process (qd-run) and returns its archive: the dict
    read_checkpoint gives of the run's final checkpoint, plus "out_dir".

    config: a config file, or its text; None with resume=CHECKPOINT (qd-run takes one or
    the other). evaluate: the function
    of the config's external task (checked on 4 genotypes first: ConfigError when it returns
    the wrong shapes); None for a built-in or plugin task. set: --set fragments. options:
    qd-run's (workers, out, quiet, no_plot, plugin, resume, continue_, unit_timeout, ...).
    Raises ConfigError on bad input, KeyboardInterrupt on SIGINT (Ctrl-C) and RunError on
    another signal or a failure; an interrupted run's checkpoint stays resumable
    (continue_=True, or resume=CHECKPOINT).
    """
    if "continue_" in options:  # "continue" is a Python keyword
        options["continue"] = options.pop("continue_")
    args = _options({"set": _sets(set)}) + _options(options)
    with tempfile.TemporaryDirectory(prefix="qdfleet-") as scratch:
        path = None if config is None else os.fspath(config)
        # Not a file, and reads as text format ("name: ...", "task { ... }"): the config's text.
        if path is not None and not os.path.exists(path) and any(c in path for c in "{:\n"):
            path = os.path.join(scratch, "config.pbtxt")
            with open(path, "w") as f:
                f.write(os.fspath(config))
        code, out_dir = run_program(path, evaluate, args)
    if code == 130:  # SIGINT: the run stopped at a checkpoint it can resume from
        raise KeyboardInterrupt
    if code != 0:
        raise RunError("qd-run", code)
    if not out_dir:  # help=True or print_config=True: nothing ran
        return None
    result = read_checkpoint(os.path.join(out_dir, "checkpoint.pb"))
    result["out_dir"] = out_dir
    return result


def read_checkpoint(path, *, frame=False, plugin=()):
    """A checkpoint.pb's archive as numpy arrays, one row an elite in ascending cell order:
    cell (n,), fitness (n,), descriptors (n, d), genotypes (n, g) float32, and centroids
    (cells, d); with its counters (generation, evaluations, ...), metrics (qd_score,
    coverage, max_fitness), digest (as qd-archive info) and config text.

    frame=True: a pandas DataFrame instead, with qd-archive export's columns (cell, fitness,
    descriptor_k, genotype_k) and the rest in its .attrs. plugin: task plugins to load first,
    for a checkpoint of a plugin's task.
    """
    for library in [plugin] if isinstance(plugin, str) else plugin:
        _qdfleet.load_plugin(os.fspath(library))
    data = _qdfleet.read_checkpoint(os.fspath(path))
    if not frame:
        return data
    import pandas

    columns = {"cell": data["cell"], "fitness": data["fitness"]}
    for k in range(data["descriptors"].shape[1]):
        columns[f"descriptor_{k}"] = data["descriptors"][:, k]
    for k in range(data["genotypes"].shape[1]):
        columns[f"genotype_{k}"] = data["genotypes"][:, k]
    table = pandas.DataFrame(columns)
    table.attrs.update({k: v for k, v in data.items() if k not in ("cell", "fitness", "descriptors", "genotypes")})
    return table
