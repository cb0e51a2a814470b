"""One spelling of the command-line keys across the console scripts.

Every entry point (``o3dcage``, ``o3dcage-verify``, ``o3dcage-bench``,
``o3dcage-synth``) passes its arguments through :func:`prepare_argv` before
Hydra parses them, so ``input=``, ``output.dir=`` and ``output.format=`` mean
the same thing in each.  A retired spelling (``out=``, ``meshes=``, ``mesh=``)
still works: it is renamed to the current key and one line on stderr names the
replacement, once per key.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Callable, Sequence, TextIO

from o3dcage.errors import O3dcageError

#: prefixes of a Hydra override that come before its key (append, force-add, delete)
_OVERRIDE_PREFIXES = ("++", "+", "~")


@dataclass(frozen=True, eq=False, slots=True)
class KeyAlias:
    """``old=VALUE`` on the command line stands for ``new=VALUE``."""

    old: str
    new: str
    #: print a deprecation notice when used; False for a shorthand that stays (``cage=`` of o3dcage-verify)
    deprecated: bool = True


@dataclass(frozen=True, eq=False, slots=True)
class CommandLine:
    """The spelling of one console script."""

    #: the script's name, the first word of its notices and errors
    prog: str
    aliases: tuple[KeyAlias, ...] = ()
    #: a rewrite that depends on the value (a glob, a boolean shorthand), applied after the renames;
    #: may raise O3dcageError for a bad value
    rewrite: Callable[[list[str]], list[str]] | None = None


def deprecation_notice(prog: str, alias: KeyAlias) -> str:
    """The one line printed when ``alias.old=`` is used."""
    return f"{prog}: '{alias.old}=' is deprecated; use '{alias.new}='"


def _split_override(arg: str) -> tuple[str, str, str] | None:
    """``+key@pkg=value`` -> (``+``, ``key``, ``@pkg=value``); None for a flag or a bare word."""
    if arg.startswith("-"):
        return None
    prefix = next((p for p in _OVERRIDE_PREFIXES if arg.startswith(p)), "")
    body = arg[len(prefix):]
    if "=" not in body and prefix != "~":  # only a deletion (``~key``) may come without a value
        return None
    cuts = [i for i in (body.find("="), body.find("@")) if i >= 0]
    end = min(cuts) if cuts else len(body)
    return prefix, body[:end], body[end:]


def rename_keys(command: CommandLine, args: Sequence[str], notices: TextIO) -> list[str]:
    """``args`` with every aliased key renamed; a notice on ``notices`` for each deprecated key used."""
    by_old = {alias.old: alias for alias in command.aliases}
    warned: set[str] = set()
    renamed = []
    for arg in args:
        parts = _split_override(arg)
        alias = by_old.get(parts[1]) if parts else None
        if alias is None:
            renamed.append(arg)
            continue
        prefix, _, rest = parts
        renamed.append(prefix + alias.new + rest)
        if alias.deprecated and alias.old not in warned:
            warned.add(alias.old)
            print(deprecation_notice(command.prog, alias), file=notices)
    return renamed


def rewrite_args(command: CommandLine, args: Sequence[str], notices: TextIO) -> list[str]:
    """The renames, then the command's value rewrite."""
    renamed = rename_keys(command, args, notices)
    return command.rewrite(renamed) if command.rewrite is not None else renamed


def prepare_argv(command: CommandLine) -> None:
    """Rewrite ``sys.argv`` for Hydra in place; a bad value is one line on stderr and exit 2."""
    try:
        sys.argv = [sys.argv[0], *rewrite_args(command, sys.argv[1:], sys.stderr)]
    except O3dcageError as error:
        print(f"{command.prog}: error: {error}", file=sys.stderr)
        sys.exit(2)
