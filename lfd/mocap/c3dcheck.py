"""C3D files checked before ezc3d sees them, and ezc3d run in a bounded child process.

ezc3d trusts the file it reads: a parameter it indexes but the file lacks (ANALOG:OFFSET) is a
segmentation fault, a corrupt dimension or description length is a multi-gigabyte allocation, a
corrupt count a loop of minutes. ``check_c3d`` parses the header and the parameter section in pure
Python first (the format: 512-byte blocks; header word 1 = parameter block, word 9 = first data
block; the parameter section = a 4-byte header, then groups and parameters, each with its name, the
offset of the next entry, type, dimensions, data and description) and refuses, with one line naming
the file, anything ezc3d would misread:

* every entry lies inside the parameter section (which ends where the data starts), names are
  letters, digits and ``_``, types are -1/1/2/4, dimension counts 0..7 (text parameters >= 1),
  description lengths >= 0, and the pointer to the next entry is exactly where the entry ends
  (ezc3d's own rule), so every allocation is bounded by the section's size;
* the numbers ezc3d indexes ([0]) hold at least one finite value; POINT:USED, POINT:FRAMES,
  ANALOG:USED and ANALOG:RATE / POINT:RATE agree with the header (ezc3d takes the parameters,
  the data layout is the header's); ANALOG:SCALE and ANALOG:OFFSET cover every channel;
  POINT:LABELS name every point;
* the data block (frames x (points x 4 + analog values) words) fits the file: else the file is
  truncated (ezc3d would read it silently, short).

What passes is read by ezc3d in a forked child (``lfd.sandbox.run_bounded``) with a wall-clock limit and an
address-space limit (RLIMIT_AS), so that what the check cannot foresee (ROTATION groups,
an ezc3d bug) is still one InputError line and never a crash or a hang of the process.
"""

from __future__ import annotations

import math
import os
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path

from lfd.errors import InputError

TYPE_BYTES = {-1: 1, 1: 1, 2: 2, 4: 4}  # parameter type byte -> bytes per element
_NAME = re.compile(rb"[A-Za-z0-9_]+")
_LONG = 65535  # the header's 16-bit frame numbers saturate here: the count is elsewhere


@dataclass
class Param:
    group_id: int
    name: str
    type: int  # -1 char, 1 byte, 2 int16, 4 float
    dims: tuple[int, ...]
    data: bytes
    dec: bool = False  # DEC floats
    offset: int = 0  # byte offset of the data in the file (0-based)

    def numbers(self) -> list[float]:
        n = len(self.data) // TYPE_BYTES[self.type]
        if self.type == 1:
            return [float(v) for v in struct.unpack(f"<{n}b", self.data)]
        if self.type == 2:
            return [float(v) for v in struct.unpack(f"<{n}h", self.data)]
        if self.type == 4:
            return [_float32(self.data[4 * i : 4 * i + 4], self.dec) for i in range(n)]
        raise TypeError("text parameter")

    def strings(self) -> list[str]:
        if not self.dims or self.dims[0] == 0:
            return []
        k = self.dims[0]
        return [self.data[i : i + k].decode("latin-1").rstrip(" \x00") for i in range(0, len(self.data), k)]


@dataclass
class C3dLayout:
    """What the check found: enough to size and cross-check ezc3d's result."""

    processor: str  # "intel" | "dec"
    points: int
    analog_channels: int
    analog_per_frame: int
    frames: int | None  # None: a long file (>= 65535 frames) whose count the header cannot hold
    float_format: bool
    data_offset: int
    frame_bytes: int
    file_size: int
    groups: dict[str, dict[str, Param]] = field(default_factory=dict)


def _float32(b: bytes, dec: bool) -> float:
    if dec:  # as ezc3d reads DEC (VAX F) floats: swap the 16-bit words, exponent - 2
        b = bytes([b[2], b[3], b[0], (b[1] - 1) & 0xFF if b[1] else 0])
    return struct.unpack("<f", b)[0]


def _int8(b: int) -> int:
    return b - 256 if b > 127 else b


def read_head(path: Path) -> tuple[bytes, int]:
    """The bytes before the data block (header + parameters; at most 256 blocks) and the file size."""
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            head = f.read(512)
            if len(head) == 512:
                data_block = int.from_bytes(head[16:18], "little")
                # up to the data block (at least the parameter block, at most 256 blocks)
                want = max(512, min(size, max(512 * (data_block - 1), 512 * head[0]), 512 * 257))
                head += f.read(want - 512)
    except OSError as e:
        raise InputError(f"{path}: cannot read ({e.strerror})") from None
    return head, size


def check_c3d(path, head: bytes | None = None, size: int | None = None) -> C3dLayout:
    """Validate ``path``'s header and parameter section (see the module docstring); InputError if bad."""
    path = Path(path)
    if head is None or size is None:
        head, size = read_head(path)

    def bad(what: str, expected: str):
        raise InputError(f"{path}: not a readable C3D file ({what}); expected {expected}")

    def truncated(what: str):
        raise InputError(f"{path}: truncated C3D: {what}")

    if size == 0:
        raise InputError(f"{path}: empty file; expected a C3D recording")
    if size < 512:
        bad(f"{size} bytes, shorter than the 512-byte header", "a header block, a parameter section and data")
    pb, key = head[0], head[1]
    if key != 0x50:
        bad(f"byte 2 is 0x{key:02x}, not the C3D key 0x50", "a C3D header block")
    if pb < 2:
        bad(f"parameter block pointer {pb}", "the parameter section at block >= 2")
    s = 512 * (pb - 1)
    if s + 4 > size:
        truncated(f"the parameter section (block {pb}) lies beyond the end of the file ({size} bytes)")
    if s + 4 > len(head):
        bad(f"parameter block pointer {pb}", "the parameter section within the first 256 blocks")
    ps, pkey, nblocks, proc = head[s : s + 4]
    if ps == 0 and pkey == 0:  # Qualisys writes zeros here; ezc3d accepts it
        ps = 1
    elif pkey != 0x50:
        bad(f"parameter section key 0x{pkey:02x} at byte {s + 2}", "0x50")
    if proc == 86:
        bad("MIPS (big-endian) processor type", "an Intel or DEC C3D (ezc3d reads no MIPS files)")
    if proc not in (84, 85):
        bad(f"processor type byte {proc} at byte {s + 4}", "84 (Intel) or 85 (DEC)")
    dec = proc == 85
    u16 = lambda i: int.from_bytes(head[i : i + 2], "little")  # noqa: E731 - header words (Intel/DEC)
    w_points, w_analog, w_first, w_last = u16(2), u16(4), u16(6), u16(8)
    w_scale = _float32(head[12:16], dec)
    w_data, w_per_frame = u16(16), u16(18)
    if w_data <= pb:
        bad(
            f"data start block {w_data} (header word 9) not after the parameter block {pb}", "data after the parameters"
        )
    data_offset = 512 * (w_data - 1)
    end = min(size, data_offset, len(head))
    if end < data_offset and size < data_offset:
        truncated(f"the file ends at byte {size}, before its data block (byte {data_offset})")
    if end < data_offset:
        bad(f"data start block {w_data}", "a parameter section of at most 255 blocks")

    # ---------------------------------------------------------------- groups and parameters
    groups: dict[int, str] = {}
    params: list[Param] = []
    pos = s + 3 + ps
    if not s + 4 <= pos < end:
        bad(
            f"first parameter at byte {pos} (byte 1 of the parameter section is {head[s]})",
            "the parameters after the section header",
        )
    while True:
        if pos + 2 > end:
            bad(
                f"the parameter section runs into the data block at byte {end} without an end marker",
                "a last entry with a zero offset or a zero name length",
            )
        nchar = _int8(head[pos])
        if nchar == 0:
            break
        gid = _int8(head[pos + 1])
        k = abs(nchar)
        name_b = bytes(head[pos + 2 : pos + 2 + k])
        q = pos + 4 + k
        if q > end:
            bad(f"entry at byte {pos + 1} runs past the parameter section", "entries inside the section")
        if gid == 0 or not _NAME.fullmatch(name_b):
            bad(
                f"entry at byte {pos + 1}: name {name_b!r}, group id {gid}",
                "names of letters, digits and _ with a nonzero group id",
            )
        name = name_b.decode("ascii")
        off = u16(pos + 2 + k)
        if gid < 0:
            if q + 1 > end:
                bad(f"group {name} runs past the parameter section", "entries inside the section")
            dl = _int8(head[q])
            if dl < 0:
                bad(f"group {name}: description length {dl}", "0..127")
            entry_end = q + 1 + dl
        else:
            if q + 2 > end:
                bad(f"parameter {name} runs past the parameter section", "entries inside the section")
            typ, nd = _int8(head[q]), _int8(head[q + 1])
            if typ not in TYPE_BYTES:
                bad(f"parameter {name}: data type {typ}", "-1 (char), 1 (byte), 2 (int16) or 4 (float)")
            if not 0 <= nd <= 7 or (nd == 0 and typ == -1):
                bad(f"parameter {name}: {nd} dimensions", "0..7 (text: 1..7)")
            if q + 2 + nd > end:
                bad(f"parameter {name} runs past the parameter section", "entries inside the section")
            dims = tuple(head[q + 2 : q + 2 + nd])
            count = math.prod(dims) if nd else 1
            d0 = q + 2 + nd
            d1 = d0 + count * TYPE_BYTES[typ]
            if d1 + 1 > end:
                bad(
                    f"parameter {name}: dimensions {list(dims)} need "
                    f"{d1 - d0} bytes at byte {d0 + 1}, past the parameter "
                    f"section (ends at byte {end})",
                    "dimensions that fit the section",
                )
            dl = _int8(head[d1])
            if dl < 0:
                bad(f"parameter {name}: description length {dl}", "0..127")
            entry_end = d1 + 1 + dl
            params.append(Param(gid, name, typ, dims, bytes(head[d0:d1]), dec, d0))
        if entry_end > end:
            bad(f"entry {name} runs past the parameter section (byte {end})", "entries inside the section")
        if gid < 0:
            groups[-gid] = name
        if off == 0:
            break
        nxt = pos + 2 + k + off
        if nxt != entry_end:
            bad(
                f"entry {name}: the pointer to the next entry (byte {nxt + 1}) is not where the entry ends "
                f"(byte {entry_end + 1})",
                "consecutive entries",
            )
        pos = nxt

    G: dict[str, dict[str, Param]] = {}
    for p in params:
        if p.group_id in groups:
            G.setdefault(groups[p.group_id], {})[p.name] = p
    for g in groups.values():
        G.setdefault(g, {})

    def num(group: str, name: str, need: int = 1) -> list[float] | None:
        p = G.get(group, {}).get(name)
        if p is None:
            return None
        if p.type == -1:
            bad(f"{group}:{name} is text", "a number")
        v = p.numbers()
        if len(v) < need:
            bad(f"{group}:{name} holds {len(v)} value(s)", f"at least {need}")
        if not all(math.isfinite(x) for x in v[: max(need, 1)]):
            bad(f"{group}:{name} = {v[: max(need, 1)]}", "finite numbers")
        return v

    if "POINT" not in G:
        bad("no POINT group", "the POINT group with USED, RATE, LABELS")
    used = num("POINT", "USED")
    if used is None:
        bad("POINT:USED missing", "the number of points")
    points = int(used[0])
    if points != w_points:
        bad(f"POINT:USED = {points} but the header says {w_points} points", "the same count")
    p_rate = num("POINT", "RATE")
    num("POINT", "SCALE")
    a_used = num("ANALOG", "USED")
    a_rate = num("ANALOG", "RATE")
    num("ANALOG", "GEN_SCALE")
    channels = int(a_used[0]) if a_used is not None else 0
    if channels < 0:
        bad(f"ANALOG:USED = {channels}", ">= 0")
    per_frame = w_per_frame
    if channels > 0 or w_analog > 0:
        if per_frame < 1 or channels * per_frame != w_analog:
            bad(
                f"ANALOG:USED = {channels} with {per_frame} samples per frame (header word 10) but the header "
                f"says {w_analog} analog values per frame",
                "USED x samples per frame = header word 3",
            )
        pr = p_rate[0] if p_rate is not None else 0.0
        ar = a_rate[0] if a_rate is not None else 0.0
        if int(pr) != 0 and int(ar / pr) != per_frame:  # ezc3d derives the samples per frame from the rates
            bad(
                f"ANALOG:RATE / POINT:RATE = {ar:g} / {pr:g} but the header says {per_frame} analog samples per frame",
                "ANALOG:RATE = samples per frame x POINT:RATE",
            )
        for what in ("SCALE", "OFFSET"):
            first = num("ANALOG", what, 0) or []
            total, i = list(first), 2
            while f"{what}{i}" in G.get("ANALOG", {}):
                total += num("ANALOG", f"{what}{i}", 0)
                i += 1
            if len(first) < min(channels, 255) or len(total) < channels:
                bad(
                    f"ANALOG:{what} holds {len(total)} value(s) for {channels} channels",
                    f"one ANALOG:{what} per channel",
                )
    if points > 0:
        labels, i = 0, 1
        while (lab := G["POINT"].get("LABELS" if i == 1 else f"LABELS{i}")) is not None:
            labels += len(lab.strings()) if lab.type == -1 else 0
            i += 1
        if labels < points:
            bad(f"POINT:LABELS name {labels} of the {points} points", "a label per point")

    # ---------------------------------------------------------------- frames and the data block
    first, last = w_first, w_last
    if first != 0:  # 1-based (some writers put 0-based numbers; ezc3d takes both)
        first -= 1
        last = last - 1 if last != 0 else 0
    if last < first:
        bad(f"frames {w_first}..{w_last} in the header", "first <= last")
    hdr_frames = last - first + 1
    fr = num("POINT", "FRAMES")
    p_frames = int(fr[0]) if fr is not None else 0
    long_file = w_last >= _LONG
    frames: int | None = hdr_frames
    if long_file:
        frames = p_frames if p_frames > hdr_frames else None
    elif p_frames != 0 and p_frames != hdr_frames:
        bad(f"POINT:FRAMES = {p_frames} but the header says {hdr_frames} frames", "the same count")
    float_format = w_scale < 0
    word = 4 if float_format else 2
    frame_bytes = points * 4 * word + channels * per_frame * word
    avail = size - data_offset
    if frame_bytes and frames is not None and frames * frame_bytes > avail:
        truncated(f"the header promises {frames} frames, the file holds {avail // frame_bytes}")
    return C3dLayout(
        "dec" if dec else "intel", points, channels, per_frame, frames, float_format, data_offset, frame_bytes, size, G
    )
