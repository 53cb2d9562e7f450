"""Contact sheets: a grid of equally sized cells, each with a label strip under it, and a title.

    layout = sheet.Layout.fit(count=12, columns=4, cell=(192, 144), labels=labels, title="fireworks")
    base = sheet.base(layout, labels, title, failures={5: "burst.count=-5: ..."})
    frame = sheet.compose(base, layout, {0: image0, 1: image1, ...})   # (H, W, 3) u8

Text is drawn with Pillow's built-in font (Aileron through FreeType where Pillow has it, else its
bitmap font), so nothing is fetched. A label that does not fit its cell's width is wrapped at its
double-space separators (then cut with an ellipsis); the strip is as tall as the longest label.
A failed cell is a dark red panel with the error wrapped inside it. Pixels of a cell's image are
copied as they are: a cell equals the render it came from, bit for bit.
"""

import dataclasses
import functools

import numpy as np

BACKGROUND = (18, 18, 20)
LABEL = (220, 220, 220)
TITLE = (250, 250, 250)
FAILED = (72, 14, 14)
FAILED_TEXT = (255, 190, 180)
PAD = 4  # px between cells and around the sheet
FONT_SIZE = 11


@functools.lru_cache(maxsize=4)
def font(size: int = FONT_SIZE):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the bitmap font only
        return ImageFont.load_default()


def line_height(size: int = FONT_SIZE) -> int:
    top, bottom = font(size).getbbox("Ag|")[1::2]
    return bottom + max(2, top)


def wrap(text: str, width: int, separator: str = "  ", size: int = FONT_SIZE) -> list[str]:
    """Lines of text no wider than width px: split at separators, over-long pieces cut with '…'."""
    face = font(size)
    lines: list[str] = []
    for piece in text.split(separator):
        joined = f"{lines[-1]}{separator}{piece}" if lines else piece
        if lines and face.getlength(joined) <= width:
            lines[-1] = joined
            continue
        while face.getlength(piece) > width and len(piece) > 1:
            piece = piece[:-2] + "…"
        lines.append(piece)
    return lines


@dataclasses.dataclass(frozen=True)
class Layout:
    """Where everything goes (parameters): `count` cells of `cell` = (w, h) px in `columns` columns,
    a label strip of `label_height` px under each, a title strip of `title_height` px on top."""

    count: int
    columns: int
    cell: tuple[int, int]
    label_height: int
    title_height: int

    @classmethod
    def fit(cls, count: int, columns: int, cell, labels, title: str = "") -> "Layout":
        columns = max(1, min(columns, count))
        lines = max((len(wrap(text, cell[0] - 2)) for text in labels), default=1)
        title_lines = len(wrap(title, columns * (cell[0] + PAD) - PAD)) if title else 0
        return cls(
            count, columns, tuple(cell), lines * line_height() + 4, title_lines * line_height() + (4 if title else 0)
        )

    @property
    def rows(self) -> int:
        return -(-self.count // self.columns)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the sheet in px."""
        w, h = self.cell
        return (PAD + self.columns * (w + PAD), PAD + self.title_height + self.rows * (h + self.label_height + PAD))

    def box(self, index: int) -> tuple[int, int]:
        """(x, y) of the top-left pixel of cell `index`'s image (row-major)."""
        row, column = divmod(index, self.columns)
        w, h = self.cell
        return PAD + column * (w + PAD), PAD + self.title_height + row * (h + self.label_height + PAD)


def base(layout: Layout, labels, title: str = "", failures=None) -> np.ndarray:
    """The sheet without its images: background, title, labels, and the panels of failed cells."""
    from PIL import Image, ImageDraw

    width, height = layout.size
    image = Image.new("RGB", (width, height), BACKGROUND)
    draw = ImageDraw.Draw(image)
    step = line_height()
    if title:
        for k, line in enumerate(wrap(title, width - 2 * PAD)):
            draw.text((PAD, PAD + k * step), line, font=font(), fill=TITLE)
    w, h = layout.cell
    for index, text in enumerate(labels):
        x, y = layout.box(index)
        for k, line in enumerate(wrap(text, w - 2)):
            draw.text((x + 1, y + h + 2 + k * step), line, font=font(), fill=LABEL)
    for index, message in (failures or {}).items():
        x, y = layout.box(index)
        draw.rectangle((x, y, x + w - 1, y + h - 1), fill=FAILED)
        lines = ["failed:"] + wrap(message, w - 6, separator=" ")
        fits = max(1, (h - 6) // step)
        if len(lines) > fits:
            lines = lines[: fits - 1] + [lines[fits - 1][:-1] + "…"]
        for k, line in enumerate(lines):
            draw.text((x + 3, y + 3 + k * step), line, font=font(), fill=FAILED_TEXT)
    return np.asarray(image, dtype=np.uint8).copy()


def compose(base_image: np.ndarray, layout: Layout, images: dict) -> np.ndarray:
    """The base with each cell's (h, w, 3) u8 image copied into its box."""
    out = base_image.copy()
    w, h = layout.cell
    for index, image in images.items():
        x, y = layout.box(index)
        out[y : y + h, x : x + w] = image
    return out


def columns_for(count: int, axes_innermost_first, most: int = 8) -> int:
    """Columns for a grid of `count` cells whose axes have these lengths (innermost first): as many
    whole inner axes as fit in `most` columns, so each row runs through them and each row is one value
    of the outer axes; a near-square grid when not even the innermost axis fits."""
    columns = 1
    for length in axes_innermost_first:
        if length <= 1:
            continue
        if columns * length > most:
            break
        columns *= length
    if columns == 1 and count > 1:
        columns = int(np.ceil(np.sqrt(count)))
    return max(1, min(most, columns))
