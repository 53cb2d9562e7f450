"""An animated GIF from paletted frames (render.palette's indices and palettes), written frame by frame.

What Pillow's writer does with optimize (its default) for the same frames, without its per-frame
conversions to RGBA to compare neighbours (most of its time, measured: ~0.3 s of 0.5 s for 120
frames of 512 x 384):

- the shared palette is the global colour table; a frame with a palette of its own carries it as a
  local table. Tables are zero-padded to a power of two entries (a GIF's sizes).
- each frame after the first holds only the bounding box of the pixels whose colour changed since
  the frame before, and inside it the unchanged pixels take a transparent index (one its changed
  pixels do not use), so that they show the frame before and code as long runs; a frame that
  changes nothing merges into the one before, which shows for both their times.
- the LZW coding is Pillow's ("gif" encoder, through Image.tobytes), with 8-bit codes as Pillow
  writes them.

The frames show exactly the colours of their indices; disposal is 0 (leave in place), the
animation loops forever.
"""

import itertools
import struct

import numpy as np

LZW_MIN_CODE_SIZE = 8


def _table_bits(entries: int) -> int:
    """The colour-table size field for at least `entries` colours: the table has 2 << field entries."""
    return max(0, (max(entries, 2) - 1).bit_length() - 1)


def _table(colors: np.ndarray, bits: int) -> bytes:
    """The (k, 3) u8 colours as a colour table of 2 << bits entries, zero-padded."""
    table = np.zeros((2 << bits, 3), np.uint8)
    table[: len(colors)] = colors
    return table.tobytes()


def _packed(colors: np.ndarray) -> np.ndarray:
    """(k, 3) u8 colours as one uint32 each, to compare pixels of frames with different palettes."""
    c = colors.astype(np.uint32)
    return (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]


def _changed(index, colors, previous_index, previous_colors) -> np.ndarray:
    """(H, W) bool: where the frame's colour differs from the frame before."""
    if colors is previous_colors or np.array_equal(colors, previous_colors):
        return index != previous_index
    return _packed(colors)[index] != _packed(previous_colors)[previous_index]


def _box(changed: np.ndarray):
    """(top, bottom, left, right), half-open, of the True pixels, or None when there are none."""
    rows = np.flatnonzero(changed.any(axis=1))
    if not len(rows):
        return None
    cols = np.flatnonzero(changed.any(axis=0))
    return rows[0], rows[-1] + 1, cols[0], cols[-1] + 1


def _lzw(index: np.ndarray) -> bytes:
    """The LZW-coded sub-blocks of a (h, w) u8 index image, as Pillow codes them."""
    from PIL import Image

    h, w = index.shape
    image = Image.frombuffer("P", (w, h), np.ascontiguousarray(index), "raw", "P", 0, 1)
    return image.tobytes("gif", "P", LZW_MIN_CODE_SIZE, 0)


def _frame_bytes(index, colors, delay_ms: int, box, changed, local: bool) -> bytes:
    """One frame: its graphic control extension, image descriptor, local table (if local) and coded
    indices of `box` (top, bottom, left, right), the unchanged pixels (where changed is given)
    transparent."""
    top, bottom, left, right = box
    crop = index[top:bottom, left:right]
    entries = len(colors)
    transparent = None
    if changed is not None:
        keep = changed[top:bottom, left:right]
        # any index the kept pixels do not use, inside the global table, or in a local one that may
        # grow by one entry for it
        used = np.bincount(crop[keep], minlength=256)
        limit = min(256, entries + 1) if local else 2 << _table_bits(entries)
        free = np.flatnonzero(used[:limit] == 0)
        if len(free):
            transparent = int(free[0])
            entries = max(entries, transparent + 1)
            crop = np.where(keep, crop, np.uint8(transparent))
    flags = 1 if transparent is not None else 0
    parts = [b"!\xf9\x04" + struct.pack("<BHBB", flags, delay_ms // 10, transparent or 0, 0)]
    descriptor = 0
    table = b""
    if local:
        bits = _table_bits(entries)
        descriptor = 0x80 | bits
        table = _table(colors, bits)
    parts.append(b"," + struct.pack("<HHHHB", left, top, right - left, bottom - top, descriptor) + table)
    parts.append(bytes([LZW_MIN_CODE_SIZE]) + _lzw(crop) + b"\0")
    return b"".join(parts)


def write(fp, frames, shared: np.ndarray, delays: list) -> None:
    """A looping GIF of frames, an iterable of ((H, W) u8 indices, (k, 3) u8 palette) (those whose
    palette is `shared`, the same object, use the global table), frame k shown delays[k] ms
    (multiples of 10), written to the binary file fp as the frames come."""
    frames = iter(frames)
    first = next(frames)
    height, width = first[0].shape
    bits = _table_bits(len(shared))
    fp.write(b"GIF89a" + struct.pack("<HHBBB", width, height, 0x80 | bits, 0, 0) + _table(shared, bits))
    fp.write(b"!\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")  # loop forever
    # Pillow, while it decodes in P mode (as imageio has it do), reads a frame without a table of its
    # own in the first frame's palette; so after a first frame with its own table, the next frame
    # of the shared palette carries it too (Pillow decodes in RGB from then on, and right)
    pillow_reads_global = first[1] is shared
    # a frame is written once the next one differs from it: until then its delay may still grow
    pending, shown = None, None  # [index, colours, delay, box, changed]; the last frame's (index, colours)
    for (index, colors), delay in zip(itertools.chain([first], frames), delays):
        if shown is None:
            box, changed = (0, height, 0, width), None
        else:
            changed = _changed(index, colors, *shown)
            box = _box(changed)
            if box is None:  # the same picture: the pending frame shows for both
                pending[2] += delay
                continue
            local = pending[1] is not shared or not pillow_reads_global
            pillow_reads_global |= local and pending[4] is not None
            fp.write(_frame_bytes(*pending, local))
        pending, shown = [index, colors, delay, box, changed], (index, colors)
    fp.write(_frame_bytes(*pending, pending[1] is not shared or not pillow_reads_global))
    fp.write(b";")
