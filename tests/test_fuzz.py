"""Fuzzing: mutated shipped levels and command lines never give a traceback.

hypothesis mutates a shipped level (values, types, keys, nesting, TOML syntax) and the
options of ``run``, ``compare``, ``sweep``, ``identify`` and ``calibrate``. The CLI runs in
this process (``sandbox.cli.main``): an exception escaping it fails the test. Every
outcome must be an exit code in {0, 1, 2, 3}; a code 2 must be one line naming the level
file or an option. Runs are kept short (the kinematic backend, at most 0.3 s simulated)
and the examples are fixed (``derandomize``), so CI is deterministic.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sandbox.cli import main

ROOT = Path(__file__).resolve().parent.parent
LEVELS = sorted((ROOT / "levels").glob("*.toml"))

ODD_VALUES = st.one_of(
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(-5, 5), max_size=3),
    st.just({}),
    st.just({"x": 1}),
    st.just([[1.0, 1.0], [1.0, 1.0]]),
    st.sampled_from([0, -1, 1e308, 1e-308, "../x", ""]),
)


def toml_value(value: Any) -> str:
    """A value as TOML text (hypothesis values TOML cannot write become strings)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return {"inf": "inf", "-inf": "-inf", "nan": "nan"}.get(repr(value), repr(value))
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'


def dotted_keys(node: Any, prefix: str = "") -> list[str]:
    keys: list[str] = []
    if isinstance(node, dict):
        for k, v in node.items():
            keys.append(prefix + k)
            keys += dotted_keys(v, f"{prefix}{k}.")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            keys.append(f"{prefix}{i}")
            keys += dotted_keys(v, f"{prefix}{i}.")
    return keys


@st.composite
def mutated_level(draw: Any, tmp: Path) -> tuple[Path, str]:
    """A shipped level with one mutation: an override, a new key, or broken TOML."""
    source = draw(st.sampled_from(LEVELS))
    text = source.read_text()
    kind = draw(st.sampled_from(["value", "value", "value", "unknown_key", "syntax"]))
    if kind == "syntax":
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.sampled_from(["=", "[", "]]", '"', "\x00", "= ="]))
        text += text[cut:]
    else:
        raw = tomllib.loads(text)
        key = draw(st.sampled_from(dotted_keys(raw)))
        if kind == "unknown_key":
            key = key + ".bogus_key"
        override = f"{key}={toml_value(draw(ODD_VALUES))}"
        path = tmp / f"{source.stem}.toml"
        path.write_text(text)
        return path, override
    path = tmp / f"{source.stem}.toml"
    path.write_text(text)
    return path, ""


OPTION_VALUES = st.sampled_from(
    ["-1", "0", "nan", "inf", "1e400", "abc", "", "2", "0.1", "9999999999999999999999", "true"]
)


@st.composite
def command(draw: Any, tmp: Path) -> list[str]:
    level, override = draw(mutated_level(tmp))
    file = str(level)
    sets = ["--set", override] if override else []
    short = ["--set", "timing.duration_s=0.3"]
    cmd = draw(st.sampled_from(["run", "compare", "sweep", "identify", "calibrate"]))
    opt = draw(OPTION_VALUES)
    if cmd == "run":
        flag = draw(
            st.sampled_from(["--seed", "--duration", "--backend", "--param", "--controller"])
        )
        value = {"--param": f"k0={opt}", "--backend": opt or "x"}.get(flag, opt)
        extra = [flag, value] if flag != "--duration" else ["--duration", opt]
        return [
            "run",
            file,
            "-b",
            "kinematic",
            "-q",
            "--no-plots",
            "--duration",
            "0.3",
            *sets,
            *extra,
            "-o",
            str(tmp / "run"),
        ]
    if cmd == "compare":
        flag = draw(st.sampled_from(["--seeds", "--controllers", "--param"]))
        value = {"--param": f"k0={opt}"}.get(flag, opt)
        base = ["compare", file, "-b", "kinematic", "-q", *short, *sets]
        if flag != "--controllers":
            base += ["-c", "smc1"]
        return [*base, flag, value, "-o", str(tmp / "cmp")]
    if cmd == "sweep":
        flag = draw(
            st.sampled_from(
                [
                    "--seeds",
                    "--first-seed",
                    "--workers",
                    "--batch",
                    "--grid",
                    "--randomize",
                    "--duration",
                ]
            )
        )
        value = {"--grid": f"robot.mu_lat={opt}", "--randomize": f"mu_scale={opt}"}.get(flag, opt)
        return [
            "sweep",
            file,
            "-b",
            "kinematic",
            "-q",
            "--no-plots",
            "--duration",
            "0.3",
            "--seeds",
            "1",
            *sets,
            flag,
            value,
            "-o",
            str(tmp / "sweep"),
        ]
    if cmd == "identify":
        return ["identify", file, *sets]
    return [
        "calibrate",
        file,
        "--views",
        draw(st.sampled_from(["1", "0", "-3", "x"])),
        "--seed",
        opt,
        *sets,
        "-o",
        str(tmp / "cal.json"),
    ]


def test_no_input_gives_a_traceback(tmp_path_factory: Any, capsys: Any) -> None:
    tmp = tmp_path_factory.mktemp("fuzz")

    @settings(
        max_examples=1000,
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(command(tmp))
    def check(argv: list[str]) -> None:
        code = main(argv)  # an exception escaping here fails the test
        err = capsys.readouterr().err
        assert code in (0, 1, 2, 3), (argv, code, err)
        if code == 2:
            assert err.count("\n") == 1, (argv, err)
            # the level file, an option, or the offending value given on the command line
            given = [a for a in argv[1:] if a.startswith("-") or "/" in a]
            given += [a.partition("=")[2] or a for a in argv[2:] if not a.startswith("-")]
            assert any(g and g in err for g in given), (argv, err)

    check()
