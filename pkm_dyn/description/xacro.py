"""The URDF text of a description's robot file: read as is, or compiled from xacro.

A ``.xacro`` file (``robot.urdf.xacro``, ``robot.xacro``) is compiled in-process with
``xacrodoc``, which bundles xacro and needs no ROS installation; ``$(find pkg)`` resolves packages
by walking up from the file to a ``package.xml`` (or through ROS when one is installed).
``package://`` mesh URIs are left as written: pkm-dyn reads no geometry.

The compiled text is what both solvers read (:attr:`pkm_dyn.description.Description.urdf_text`):
the description's reader parses it, and the Pinocchio model is built from the same string, so no
temporary URDF file is written and nothing can make the two sides read different files.

A xacro file is a program (it evaluates ``${...}`` Python expressions): compile only files you
trust, as with ``xacro`` itself.
"""
from __future__ import annotations

import contextlib
import io
import re
import sys
from pathlib import Path

from ..errors import DescriptionError

XACRO_SUFFIX = ".xacro"
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
#: The encoding an XML declaration names (``<?xml version="1.0" encoding="..."?>``); UTF-8 otherwise.
_DECLARED_ENCODING = re.compile(rb"""(?:\xef\xbb\xbf)?\s*<\?xml[^>]*?encoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")


def is_xacro(path: str | Path) -> bool:
    """True for ``*.xacro`` (``robot.urdf.xacro`` included), case-insensitive."""
    return Path(path).name.lower().endswith(XACRO_SUFFIX)


def robot_stem(path: str | Path) -> str:
    """The robot's file stem: ``robot`` for ``robot.urdf``, ``robot.xacro`` and ``robot.urdf.xacro``."""
    name = Path(path).name
    for suffix in (XACRO_SUFFIX, ".urdf"):
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    return name


def compile_xacro(path: str | Path) -> str:
    """Compile a xacro file into URDF XML text. Raises :class:`DescriptionError` (one line).

    What xacro itself prints (warnings such as "redefining global symbol", the file stack of an
    error) is gathered: on success it is repeated as one ``pkm-dyn: warning:`` line on stderr, on
    failure it is appended to the error line.
    """
    source = str(path)
    file = Path(path)
    if not file.is_file():
        raise DescriptionError(source, "xacro file not found" if not file.exists() else "is not a file")
    from xacrodoc import XacroDoc

    printed = io.StringIO()
    try:
        with contextlib.redirect_stderr(printed), contextlib.redirect_stdout(printed):
            document = XacroDoc.from_file(file, walk_up=True, resolve_packages=False)
            text = str(document.to_urdf_string(pretty=False))
    except Exception as err:  # xacro raises many types (XacroException, NameError, ExpatError, ...)
        detail = re.sub(r"^<class '[\w.]+'>: ", "", " ".join(str(err).split())) or type(err).__name__
        said = _one_line(printed.getvalue())
        raise DescriptionError(
            source, f"xacro cannot compile this file: {detail[:300]}" + (f" (xacro: {said[:200]})" if said else "")) from err
    said = _one_line(printed.getvalue())
    if said:
        print(f"pkm-dyn: warning: {source}: xacro: {said[:300]}", file=sys.stderr)
    return text


def _one_line(text: str) -> str:
    """xacro's printed lines joined into one, colour codes removed."""
    lines = [" ".join(_ANSI.sub("", line).split()) for line in text.splitlines()]
    return "; ".join(line for line in lines if line)


def urdf_text(path: str | Path) -> str:
    """The URDF XML of ``path``: the file's text, or its compiled output for a xacro file."""
    if is_xacro(path):
        return compile_xacro(path)
    source = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError as err:
        raise DescriptionError(source, "URDF file not found") from err
    except IsADirectoryError as err:
        raise DescriptionError(source, "is a folder, not a URDF file") from err
    except OSError as err:
        raise DescriptionError(source, f"cannot read the URDF: {err.strerror}") from err
    declared = _DECLARED_ENCODING.match(data)
    encoding = declared.group(1).decode("ascii") if declared else "utf-8"
    if encoding.lower().replace("_", "-") in ("utf-8", "utf8"):
        encoding = "utf-8-sig"  # tolerates a byte-order mark
    try:
        return data.decode(encoding)
    except LookupError as err:
        raise DescriptionError(source, f"the URDF declares an unknown encoding {encoding!r}") from err
    except UnicodeDecodeError as err:
        shown = "UTF-8" if encoding == "utf-8-sig" else encoding
        raise DescriptionError(source, f"the URDF is not {shown} text (byte {err.start}; declare its encoding in <?xml ...?>)") from err
