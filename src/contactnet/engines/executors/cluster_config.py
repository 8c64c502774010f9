"""What a Slurm job array asks of the cluster: partition, time limit, CPUs and memory per task,
extra `#SBATCH` lines; from the command line or from the `[cluster]` table of a TOML file.

Command-line values win over the file's. A bad key or value names the file, the key and the
accepted form, since a typo there would otherwise surface as an sbatch error minutes later.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from contactnet.errors import ContactnetError, locate

# the table of a config file that holds these options
TABLE = "cluster"
# what a task gets when nothing is said: one core for an hour (smoke cases take seconds, a
# paper-size run about half an hour on one core)
DEFAULT_TIME_LIMIT_MIN = 60
# Slurm's own time formats (sbatch --time): M, M:S, H:M:S, D-H, D-H:M, D-H:M:S
_TIME = re.compile(r"^(?:(?P<d>\d+)-)?(?P<a>\d+)(?::(?P<b>\d+))?(?::(?P<c>\d+))?$")
# Slurm's memory sizes (sbatch --mem): a whole number with an optional unit K, M, G, T
_MEM = re.compile(r"^\d+[KMGT]?$")


@dataclass(frozen=True)
class ClusterOptions:
    """The resources of every task of one job array (None: the cluster's default)."""

    partition: str | None = None
    time_limit_min: int = DEFAULT_TIME_LIMIT_MIN
    cpus_per_task: int = 1
    mem: str | None = None
    sbatch_lines: tuple[str, ...] = field(default=())

    def sbatch_directives(self) -> list[str]:
        """`#SBATCH ...` lines of these options (beside the array and log lines of a script)."""
        lines = [f"#SBATCH --time={self.time_limit_min}", f"#SBATCH --cpus-per-task={self.cpus_per_task}"]
        if self.partition:
            lines.append(f"#SBATCH --partition={self.partition}")
        if self.mem:
            lines.append(f"#SBATCH --mem={self.mem}")
        return lines + [f"#SBATCH {line}" for line in self.sbatch_lines]


def parse_time_limit(text: str, where: str) -> int:
    """Minutes of a Slurm time limit ('90', '1:30:00', '2-00:00:00'); located error otherwise."""
    m = _TIME.match(str(text).strip())
    if m is None:
        raise ContactnetError(f"time limit {text!r} is not a Slurm time", where,
                              "give minutes (90) or Slurm's forms H:M:S (1:30:00) or D-H:M:S (2-00:00:00)")
    d = int(m["d"] or 0)
    parts = [int(p) for p in (m["a"], m["b"], m["c"]) if p is not None]
    if m["d"] is not None:                     # D-H, D-H:M, D-H:M:S
        h, mi, s = (parts + [0, 0])[:3]
    elif len(parts) == 3:                      # H:M:S
        h, mi, s = parts
    else:                                      # M or M:S
        h, (mi, s) = 0, (parts + [0])[:2]
    minutes = d * 1440 + h * 60 + mi + (1 if s else 0)     # Slurm rounds seconds up to a minute
    if minutes < 1:
        raise ContactnetError(f"time limit {text!r} is shorter than a minute", where, "give at least 1 minute")
    return minutes


def parse_sbatch_line(text: str, where: str) -> str:
    """One extra sbatch option ('--qos=high' or '#SBATCH --qos=high'), as '--qos=high'."""
    line = str(text).strip()
    if line.startswith("#SBATCH"):
        line = line[len("#SBATCH"):].strip()
    if not line.startswith("-") or "\n" in line:
        raise ContactnetError(f"sbatch line {text!r} is not an sbatch option", where,
                              "give one option per line, such as --qos=high or --account=myproject")
    return line


def _check_mem(text: str, where: str) -> str:
    if not _MEM.match(str(text).strip()):
        raise ContactnetError(f"memory {text!r} is not a Slurm size", where,
                              "give a whole number with an optional unit K, M, G or T, such as 4G")
    return str(text).strip()


def _positive_int(value: Any, where: str, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ContactnetError(f"{name} {value!r} must be a whole number of at least 1", where,
                              f"for example {name.replace('_', '-')} = 2")
    return value


# the [cluster] keys and how each value is checked: key -> (field, check(value, where))
def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ContactnetError(f"{value!r} is not a name", where, 'give a quoted name, such as partition = "debug"')
    return value.strip()


_KEYS = {
    "partition": ("partition", _string),
    "time_limit": ("time_limit_min", lambda v, w: parse_time_limit(str(v), w)),
    "cpus_per_task": ("cpus_per_task", lambda v, w: _positive_int(v, w, "cpus_per_task")),
    "mem": ("mem", lambda v, w: _check_mem(str(v), w)),
    "sbatch_lines": ("sbatch_lines", lambda v, w: _lines(v, w)),
}


def _lines(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise ContactnetError(f"{value!r} is not a list of sbatch options", where,
                              'give a list, such as sbatch_lines = ["--qos=high"]')
    return tuple(parse_sbatch_line(v, where) for v in value)


def _key_line(text: str, key: str) -> int | None:
    """The line of `key = ...` in the file's text (TOML errors and values carry no line)."""
    for number, line in enumerate(text.splitlines(), 1):
        if re.match(rf"^\s*{re.escape(key)}\s*=", line):
            return number
    return None


def read_cluster_config(path: Path) -> dict[str, Any]:
    """The [cluster] table of a TOML file as ClusterOptions field values, every key checked."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ContactnetError(f"cannot read the cluster config: {exc.strerror or exc}", str(path),
                              "give --cluster-config a readable TOML file with a [cluster] table") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ContactnetError(f"the cluster config is not valid TOML: {exc}", str(path),
                              "fix the syntax (TOML: key = value under [cluster])") from None
    table = data.get(TABLE)
    if not isinstance(table, dict):
        raise ContactnetError(f"the cluster config has no [{TABLE}] table", str(path),
                              f"put the options under a [{TABLE}] line: {', '.join(_KEYS)}")
    values: dict[str, Any] = {}
    for key, value in table.items():
        where = locate(path, _key_line(text, key), f"{TABLE}.{key}")
        if key not in _KEYS:
            raise ContactnetError(f"unknown key {key!r} in [{TABLE}]", where, f"the keys are: {', '.join(_KEYS)}")
        name, check = _KEYS[key]
        values[name] = check(value, where)
    return values


def cluster_options(config: Path | None = None, *, partition: str | None = None, time_limit: str | None = None,
                    cpus_per_task: int | None = None, mem: str | None = None,
                    sbatch_lines: list[str] | tuple[str, ...] = ()) -> ClusterOptions:
    """The options of a job array: the config file's [cluster] table, then the command line's
    values over it (extra sbatch lines of both are kept, the file's first)."""
    options = ClusterOptions()
    if config is not None:
        options = replace(options, **read_cluster_config(config))
    given: dict[str, Any] = {}
    if partition is not None:
        given["partition"] = _string(partition, "--partition")
    if time_limit is not None:
        given["time_limit_min"] = parse_time_limit(time_limit, "--time-limit")
    if cpus_per_task is not None:
        given["cpus_per_task"] = _positive_int(cpus_per_task, "--cpus-per-task", "cpus_per_task")
    if mem is not None:
        given["mem"] = _check_mem(mem, "--mem")
    if sbatch_lines:
        given["sbatch_lines"] = options.sbatch_lines + tuple(parse_sbatch_line(s, "--sbatch-line") for s in sbatch_lines)
    return replace(options, **given)


__all__ = ["ClusterOptions", "cluster_options", "read_cluster_config", "parse_time_limit", "parse_sbatch_line",
           "TABLE", "DEFAULT_TIME_LIMIT_MIN"]
