"""Argument helpers shared by the commands: ``--set name=value``, grids ``start:stop:count``."""
from __future__ import annotations

import argparse

import numpy as np

from pysweep.errors import InputError


def parse_assignments(items: list[str] | None, what: str = "--set") -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InputError(f"{what} {item!r} is not of the form name=value", value=item,
                             rule="name=value, e.g. krnl2=2.7e-8", fix=f"write {what} NAME=VALUE")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise InputError(f"{what} {item!r}: {value!r} is not a number", value=value,
                             rule="the value is a real number", fix="e.g. F=300 or krnl2=2.7e-8") from None
    return out


def parse_grid(text: str, name: str = "grid") -> np.ndarray:
    """``start:stop:count`` (count points, both ends included) or a single number."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            return np.array([float(parts[0])])
        if len(parts) == 3:
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        else:
            raise ValueError
    except ValueError:
        raise InputError(f"{name} {text!r} is not start:stop:count", value=text,
                         rule="start:stop:count with count a whole number, or one number",
                         fix=f"e.g. {name} 0:500:251") from None
    if count < 1:
        raise InputError(f"{name} {text!r} has {count} points", value=count,
                         rule="a grid has at least 1 point", fix=f"e.g. {name} {parts[0]}:{parts[1]}:50")
    return np.linspace(start, stop, count)


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", default="nondimensional",
                        help="a shipped model (nondimensional, dimensional, linear, duffing, lorenz) "
                        "or a Modelica class name inside --mo")
    parser.add_argument("--mo", default=None, help="a .mo file of your own")
    parser.add_argument("--fmu", default=None, help="use this FMU instead of building one")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter (repeatable)")


def nonnegative_float(text: str) -> float:
    """argparse type: a number >= 0 (a time span such as --t-transient)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative; t_transient is a time span >= 0")
    return value


def add_interface_arguments(parser: argparse.ArgumentParser) -> None:
    """--interface and --states of every time-domain command (FMUSystem's keywords)."""
    parser.add_argument("--interface", default=None, choices=("co-simulation", "model-exchange"),
                        help="drive the FMU's co-simulation solver or integrate its model-exchange derivatives "
                        "with pysweep's DOP853 (default: co-simulation for pysweep's FMUs, else model exchange)")
    parser.add_argument("--states", default=None, metavar="NAME,...",
                        help="the continuous states, for an FMU that declares no derivatives")


def interface_options(args) -> dict:
    states = getattr(args, "states", None)
    return {"interface": getattr(args, "interface", None),
            "states": None if not states else [s.strip() for s in states.split(",") if s.strip()]}
