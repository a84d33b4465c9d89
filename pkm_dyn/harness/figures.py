"""Saving report figures: one file per format (``--format png,svg,pdf``) at ``--dpi``."""
from __future__ import annotations

from pathlib import Path

from pkm_dyn.errors import OptionError

#: The formats a report can write its figures in.
FIGURE_FORMATS = ("png", "svg", "pdf")
#: Default raster resolution [dots per inch] of PNG figures.
DEFAULT_DPI = 110.0
#: zlib level of PNG files: 3 writes a report figure in 60 % of the time of PIL's default 6 (31
#: against 53 ms for the 1386 x 760 residuals figure, measured), and the file is the same size
#: (183 against 184 KB): flat colours and anti-aliased lines compress as well at either level.
PNG_COMPRESS_LEVEL = 3


def parse_formats(value: str | tuple[str, ...] | list[str] | None) -> tuple[str, ...]:
    """``"png,svg"`` (or a sequence) as a tuple of formats, in the given order without repeats.
    Raises :class:`~pkm_dyn.errors.OptionError` (``--format``) for an unknown or empty one."""
    if value is None:
        return ("png",)
    parts = [p.strip().lower() for p in (value.split(",") if isinstance(value, str) else value)]
    if not parts or any(not p for p in parts):
        raise OptionError("--format", f"expects a comma-separated list of {', '.join(FIGURE_FORMATS)}, got {value!r}")
    unknown = [p for p in parts if p not in FIGURE_FORMATS]
    if unknown:
        raise OptionError("--format", f"unknown format {unknown[0]!r} (use {', '.join(FIGURE_FORMATS)})")
    return tuple(dict.fromkeys(parts))


def save_figure(fig, folder: Path, stem: str, formats: tuple[str, ...] = ("png",),
                dpi: float = DEFAULT_DPI) -> dict[str, Path]:
    """Write ``fig`` as ``folder/stem.<format>`` for each format (``dpi`` sets the PNG's
    resolution and the raster parts of the others); returns them by file name."""
    paths = {}
    for fmt in formats:
        path = Path(folder) / f"{stem}.{fmt}"
        options = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if fmt == "png" else {}
        fig.savefig(path, dpi=dpi, format=fmt, metadata=_fixed_metadata(fmt), **options)
        paths[path.name] = path
    return paths


def _fixed_metadata(fmt: str) -> dict | None:
    """No creation date in SVG/PDF (identical runs give identical files)."""
    if fmt == "svg":
        return {"Date": None}
    if fmt == "pdf":
        return {"CreationDate": None}
    return None
