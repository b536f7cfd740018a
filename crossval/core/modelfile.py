"""Checks of an MJCF file before MuJoCo compiles it, and MuJoCo's messages in one line.

* :func:`check_model_file` -- the path is a readable, non-empty regular file;
  a missing file, a folder, a FIFO or device (never opened: a read could block
  for ever), an unreadable file and an empty file are each named as such.
* :func:`check_xml_numbers` -- a NaN or infinity written in the file is named
  by element and attribute, as written (MuJoCo compiles some silently).
* :func:`check_confined` -- every file the MJCF makes MuJoCo read
  (``<include>``, mesh/hfield/skin/texture/flexcomp/model ``file*``
  attributes, and the ``<compiler meshdir/texturedir/assetdir>`` prefixes)
  lies inside the model's folder, so that a variant never reads, and a sweep
  never copies, a file from elsewhere. Paths are combined and normalised as
  text, as MuJoCo does (:func:`joined`), before the file system follows any
  link; a DOCTYPE or entity declaration, which Python's parser would expand
  and MuJoCo's would not, is refused outright; a referenced FIFO or device is
  refused before anything opens it.
* :func:`one_line` -- MuJoCo's multi-line messages folded into one line.
"""
from __future__ import annotations

import os
import re
import stat
import xml.etree.ElementTree as ET
from xml.parsers import expat
from pathlib import Path

from .errors import ModelError

# ---------------------------------------------------------------------------------- messages
_TINYXML = re.compile(r"Error=(\w+)\s+ErrorID=\d+\s+\(0x[0-9a-fA-F]+\)\s+Line number=(\d+)")


def one_line(message: str) -> str:
    """Fold a (MuJoCo) message into one line.

    Lines are joined with ``"; "`` (a line ending in ``:`` just with a space),
    runs of whitespace collapse, and tinyxml's ``Error=XML_ERROR_PARSING
    ErrorID=15 (0xf) Line number=3`` becomes ``XML_ERROR_PARSING at line 3``.
    """
    out = ""
    for line in str(message).splitlines():
        line = " ".join(line.split())
        if line:
            out += ("" if not out else " " if out.endswith(":") else "; ") + line
    return _TINYXML.sub(lambda m: f"{m[1]} at line {m[2]}", out)


# ---------------------------------------------------------------------------------- the file
def check_model_file(path: str | os.PathLike) -> Path:
    """Refuse a model path that is missing, a folder, unreadable, special or empty.

    Raises
    ------
    ModelError
        Naming the file and which of these it is ("file not found", "is a
        folder, not an MJCF file", "cannot be read (Permission denied)",
        "is empty", ...).
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        broken = f" (broken symbolic link to {os.readlink(p)})" if p.is_symlink() else ""
        raise ModelError(p, f"file not found{broken}") from None
    except NotADirectoryError:
        raise ModelError(p, "file not found (a part of the path is a file, not a folder)") from None
    except OSError as exc:
        raise ModelError(p, f"cannot be reached ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ModelError(p, "is a folder, not an MJCF file")
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _SPECIAL if test(st.st_mode)), "special")
        raise ModelError(p, f"is {kind}, not a regular file: give the MJCF file itself")
    try:
        with open(p, "rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise ModelError(p, f"cannot be read ({exc.strerror})") from None
    if not head.strip() and st.st_size <= len(head):
        raise ModelError(p, "is empty" if st.st_size == 0 else "is empty (only white space)")
    return p


# ---------------------------------------------------------------------- files it makes MuJoCo read
# Which compiler folder prefixes a file attribute, as measured with MuJoCo 4.1
# ("Error opening file" names the path tried): meshdir (else assetdir) for
# mesh, hfield, skin and flexcomp; texturedir (else assetdir) for texture; none
# for a <model> asset. An asset inside an included file is tried first below
# the included file's folder, then without it; an <include> is tried first
# beside the main file, then beside the including file. Every candidate that
# exists is checked, so the order does not matter here.
_DIR_OF = {"mesh": "meshdir", "hfield": "meshdir", "skin": "meshdir", "flexcomp": "meshdir",
           "texture": "texturedir", "model": None}


class _Declaration(Exception):
    """A DOCTYPE or entity declaration met by the pre-pass of :func:`_parse`."""


def _refuse_declarations(data: bytes, file: Path, model: Path) -> None:
    """ModelError for a DOCTYPE or an entity declaration anywhere in ``data``.

    Python's parser expands the entities a DOCTYPE declares; MuJoCo's does not (it keeps
    ``&f;`` as text), so the two would read different paths out of one attribute. Such a
    file is refused outright, before either expands anything (the billion laughs included).
    """
    parser = expat.ParserCreate()

    def refuse(*_):
        raise _Declaration

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    try:
        parser.Parse(data, True)
    except _Declaration:
        where = "" if file == model else f"{file}: "
        raise ModelError(model, f"{where}line {parser.CurrentLineNumber}: a DOCTYPE or entity "
                                "declaration; model files may not declare XML entities "
                                "(MuJoCo does not expand them as Python does): remove it") from None
    except expat.ExpatError:
        pass                                     # a syntax error: named by the parse that follows


def _parse(file: Path, model: Path) -> ET.Element:
    try:
        data = file.read_bytes()
    except OSError as exc:
        raise ModelError(model, f"cannot read {file} ({exc.strerror})") from None
    _refuse_declarations(data, file, model)
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        where = "" if file == model else f" in {file}"
        raise ModelError(model, f"could not load the MJCF: XML syntax error{where}: "
                                f"{one_line(str(exc))}") from None


def joined(*parts: str | os.PathLike) -> Path:
    """Path parts joined and normalised as text, the way MuJoCo combines a file name with its
    folders: ``a/../b`` is ``b`` whether ``a`` exists or not (measured with MuJoCo 4.2: an
    ``<include file="nothere/../../x.xml">`` reads ``../x.xml``). Symbolic links are then
    followed by the file system, as when MuJoCo opens the result."""
    return Path(os.path.normpath(os.path.join(*map(os.fspath, parts))))


_SPECIAL = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
            (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def not_a_file(path: str | os.PathLike) -> str | None:
    """None for a regular file; otherwise what ``path`` is instead ("file not found", "is a
    folder", "is a FIFO (named pipe), not a regular file", ...), for a one-line refusal that
    never opens it (reading a FIFO or a device could block for ever)."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return "file not found"
    if stat.S_ISDIR(mode):
        return "is a folder, not a file"
    if not stat.S_ISREG(mode):
        kind = next((k for test, k in _SPECIAL if test(mode)), "special")
        return f"is {kind}, not a regular file"
    return None


def _is_file(model: Path, what: str, path: Path) -> bool:
    """Whether ``path`` is a regular file; ModelError if it is a FIFO, device or socket (reading
    one could block for ever), so that nothing ever opens it."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return False
    for test, kind in _SPECIAL:
        if test(mode):
            raise ModelError(model, f"{what}: {path} is {kind}, not a regular file")
    return stat.S_ISREG(mode)


def _expand(model: Path, check, parents: dict | None = None) -> list[tuple[ET.Element, Path]]:
    """Every element of the model and its includes, with the folder of the file it is in.

    ``parents``, if given, is filled with each element's parent element.
    """
    out: list[tuple[ET.Element, Path]] = []
    base = model.parent

    def visit(file: Path, chain: tuple[Path, ...]) -> None:
        root = _parse(file, model)
        if parents is not None:
            parents.update({c: p for p in root.iter() for c in p})
        for el in root.iter():
            out.append((el, file.parent))
            if el.tag != "include" or "file" not in el.attrib:
                continue
            name = el.attrib["file"]
            what = f"<include file={name!r}>"
            found = [c for c in dict.fromkeys((joined(base, name), joined(file.parent, name)))
                     if _is_file(model, what, c)]
            for c in found:
                check(what, c)
            if found:
                nxt = found[0].resolve()
                if nxt in chain:
                    raise ModelError(model, f"<include file={name!r}> includes itself ({nxt})")
                visit(found[0], chain + (nxt,))

    visit(model, (model.resolve(),))
    return out


_NONFINITE = ("nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity")


def check_xml_numbers(path: str | os.PathLike) -> None:
    """ModelError naming the element and attribute of a NaN or inf written in the MJCF.

    MuJoCo does not always pass these on: a NaN pair friction compiles as the
    default 1 with only a printed warning, so the file is read as the user wrote it.
    """
    model = Path(path)
    parents: dict = {}
    for el, _ in _expand(model, lambda what, target: None, parents):
        for attr, value in el.attrib.items():
            if any(tok.lower() in _NONFINITE for tok in value.split()):
                up = parents.get(el)
                tag = lambda e: f"<{e.tag}" + (  # noqa: E731
                    f" name={e.attrib['name']!r}" if "name" in e.attrib else "") + ">"
                what = (tag(up) if up is not None else "") + tag(el)
                raise ModelError(model, f"{what} {attr}={value!r} holds a value that is not a "
                                        "finite number")


def _inside(model: Path, what: str, target: Path) -> None:
    root = model.parent.resolve()
    real = Path(target).resolve()
    if real != root and root not in real.parents:
        raise ModelError(model, f"{what} resolves to {real}, outside the model's folder {root}; "
                                "copy the file into that folder")


def check_confined(path: str | os.PathLike, allow_outside: bool = False) -> tuple[Path, ...]:
    """Check that every file the MJCF refers to lies inside its folder (or subfolders).

    Parameters
    ----------
    path : str or Path
        The main MJCF file.
    allow_outside : bool
        Only list the files, refuse nothing outside (syntax errors still raise).

    Returns
    -------
    tuple of Path
        The existing files referred to (includes and assets), resolved.

    Raises
    ------
    ModelError
        Naming the attribute and the resolved path of the first file outside,
        a compiler folder outside, an include cycle, or an XML syntax error
        (one line, with its line and column).
    """
    model = Path(path)
    check = (lambda what, p: None) if allow_outside else (lambda what, p: _inside(model, what, p))
    elements = _expand(model, check)
    base = model.parent
    dirs: dict[str, str] = {}
    strip = False
    for el, _ in elements:                       # the last value in document order wins
        if el.tag == "compiler":
            dirs.update({k: el.attrib[k] for k in ("meshdir", "texturedir", "assetdir")
                         if k in el.attrib})
            strip = el.attrib.get("strippath", str(strip)).lower() == "true"
    for key, value in dirs.items():
        check(f"<compiler {key}={value!r}>", joined(base, value))
    found: list[Path] = []
    for el, folder in elements:
        if el.tag == "include":
            name = el.attrib.get("file", "")
            found += [c.resolve() for c in dict.fromkeys((joined(base, name), joined(folder, name)))
                      if c.is_file()]
            continue
        for attr, value in el.attrib.items():
            if not attr.startswith("file"):
                continue
            what = f"<{el.tag} {attr}={value!r}>"
            for c in _candidates(el.tag, value, dirs, base, folder, strip):
                if _is_file(model, what, c):
                    check(what, c)
                    found.append(c.resolve())
    return tuple(dict.fromkeys(found))


def _candidates(tag: str, value: str, dirs: dict, base: Path, folder: Path, strip: bool):
    key = _DIR_OF.get(tag, "all")
    if key == "all":                             # an element not measured: every prefix
        prefixes = [""] + list(dirs.values())
    elif key is None:
        prefixes = [""]
    else:
        prefixes = [dirs.get(key, dirs.get("assetdir", ""))]
    names = [value] + ([Path(value).name] if strip else [])
    sub = os.path.relpath(folder, base)
    out = []
    for pre in prefixes:
        for name in names:
            out += [joined(base, pre, sub, name), joined(base, pre, name)]
    return dict.fromkeys(out)
