"""python3 -m qdfleet: a Python evaluation function as a qd-worker or qd-run process.

  python3 -m qdfleet serve FUNCTION (--task NAME[@VERSION] | --config CONFIG [--set TEXT]...) [qd-worker options]
  python3 -m qdfleet run (CONFIG | --resume CHECKPOINT) FUNCTION [qd-run options]

FUNCTION is module:function (imported from PYTHONPATH) or path/to/file.py:function. The
exit codes are the programs' own: 0 done, 1 failure, 2 bad input (said on stderr), 3 a hung
evaluation.
"""

import importlib
import importlib.util
import os
import sys

from . import ConfigError, OutputError, run_program, serve_program

USAGE = __doc__.split("\n\n")[1]


def load_function(spec):
    """The callable module:function or file.py:function names."""
    module_name, sep, function_name = spec.rpartition(":")
    if not sep or not module_name or not function_name:
        raise ConfigError(f"'{spec}': name the function as module:function or path/to/file.py:function")
    try:
        if module_name.endswith(".py"):
            if not os.path.isfile(module_name):
                raise ConfigError(f"'{module_name}': no such file")
            # As `python3 FILE.py` would: its directory first on the path, the module in
            # sys.modules (dataclasses and pickling look it up there).
            name = os.path.basename(module_name)[:-3]
            sys.path.insert(0, os.path.dirname(os.path.abspath(module_name)))
            loader = importlib.util.spec_from_file_location(name, module_name)
            module = importlib.util.module_from_spec(loader)
            sys.modules[name] = module
            loader.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except ConfigError:
        raise
    except Exception as e:  # an import error, a syntax error, an exception at import
        raise ConfigError(f"cannot load '{module_name}': {type(e).__name__}: {e}") from e
    function = getattr(module, function_name, None)
    if not callable(function):
        raise ConfigError(f"'{module_name}' has no function '{function_name}'")
    return function


def take(args, flag):
    """Removes every `flag VALUE` (or flag=VALUE) from args and returns the values."""
    values, rest, i = [], [], 0
    while i < len(args):
        if args[i] == flag:
            if i + 1 == len(args):
                raise ConfigError(f"{flag} needs a value")
            values.append(args[i + 1])
            i += 2
        elif args[i].startswith(flag + "="):
            values.append(args[i][len(flag) + 1:])
            i += 1
        else:
            rest.append(args[i])
            i += 1
    args[:] = rest
    return values


def main(argv):
    if argv and argv[0] in ("-h", "--help"):
        print("usage:\n" + USAGE)
        return 0
    if len(argv) < 2 or argv[0] not in ("serve", "run"):
        print("usage:\n" + USAGE, file=sys.stderr)
        return 2
    command, args = argv[0], list(argv[1:])
    try:
        if command == "serve":
            function = load_function(args.pop(0))
            tasks, configs, sets = take(args, "--task"), take(args, "--config"), take(args, "--set")
            if len(tasks) > 1 or len(configs) > 1:
                raise ConfigError("serve: one --task or --config")
            return serve_program(function, tasks[0] if tasks else None, configs[0] if configs else None, sets, args)
        if args[:1] == ["--resume"] and len(args) >= 3:  # no CONFIG: the checkpoint's
            config, args = None, [args[2]] + args[:2] + args[3:]
        elif len(args) >= 2:
            config = args.pop(0)
        else:
            raise ConfigError("run: (CONFIG | --resume CHECKPOINT) FUNCTION [qd-run options]")
        code, _ = run_program(config, load_function(args.pop(0)), args)
        return code
    except ConfigError as e:
        print(f"qdfleet {command}: error: {e}", file=sys.stderr)
        return 2
    except OutputError as e:
        print(f"qdfleet {command}: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
