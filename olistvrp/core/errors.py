"""One error funnel for input: whatever goes wrong while a file is read or a value is checked becomes an
`InputError`, one line naming the file (and where in it), which every command prints as
`olistvrp <command>: error: ...` with exit status 2.

    with reading(path, "native instance file"):
        data = np.load(path)

Decoders raise whatever their authors chose (zlib.error on a corrupt deflate stream, RuntimeError on an
encrypted zip member, NotImplementedError on an unknown compression method, OverflowError or TypeError on a
value of the wrong kind); inside `reading` each of them is damage or hostility of that file, not a bug.
"""

from __future__ import annotations

import contextlib
import csv
import gzip
import io
import os
import pickle
import struct
import zipfile
import zlib
from collections.abc import Iterator, Sequence
from pathlib import Path


class InputError(ValueError):
    """Input that cannot be used: one line naming the file, column or section, line and value."""


# What decoding a hostile file may raise (pyarrow's errors subclass ValueError, TypeError, NotImplementedError,
# KeyError or OSError; pandas' parser errors are ValueErrors).
READ_FAILURES: tuple[type[BaseException], ...] = (
    ValueError,
    TypeError,
    OverflowError,
    ZeroDivisionError,
    LookupError,
    AttributeError,
    RuntimeError,
    NotImplementedError,
    EOFError,
    RecursionError,
    zlib.error,
    struct.error,
    pickle.UnpicklingError,
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    gzip.BadGzipFile,
)

# What the command line turns into one line and exit 2 when a command raises it outside `reading`: failures
# that only input can cause. TypeError, AttributeError and the like stay tracebacks there: outside a reader
# they are bugs.
INPUT_FAILURES: tuple[type[BaseException], ...] = (
    ValueError,
    OverflowError,
    EOFError,
    zlib.error,
    struct.error,
    pickle.UnpicklingError,
    zipfile.BadZipFile,
)


def one_line(text: object) -> str:
    """`text` with every run of whitespace (newlines included) as one space."""
    return " ".join(str(text).split())


def describe(error: BaseException) -> str:
    """The error's message, with its type when the message alone would not say what happened."""
    message = one_line(error)
    if isinstance(error, ValueError) and not isinstance(error, UnicodeError):
        return message or type(error).__name__  # the readers' own messages say what is wrong
    kind = f"{type(error).__module__}.{type(error).__name__}".removeprefix("builtins.")
    return f"{kind}: {message}" if message else kind


def input_error(path: str | os.PathLike | None, what: str | None, error: BaseException) -> InputError:
    """`error` as an InputError naming `path` (and `what` it was read as) unless its message already does."""
    message = describe(error)
    where = "" if path is None else str(path)
    if where and message.startswith(where):
        return InputError(message)
    prefix = ": ".join(p for p in (where, f"not a readable {what}" if what else "") if p)
    return InputError(f"{prefix}: {message}" if prefix else message)


@contextlib.contextmanager
def reading(path: str | os.PathLike | None, what: str | None = None) -> Iterator[None]:
    """Turn every failure of reading `path` (as `what`, e.g. "native instance file") into one InputError.

    A missing file stays a FileNotFoundError and other operating-system errors stay OSErrors (with the
    path when they had none), so that the command line says "not found" or "permission denied" as it
    always has; a gzip stream that is not one is damage, an InputError.

    Parameters
    ----------
    path
        The file being read; messages that do not name it already are prefixed with it.
    what
        What the file is read as, for the message ("not a readable <what>: ...").
    """
    try:
        yield
    except InputError:
        raise  # it already says where
    except gzip.BadGzipFile as error:
        raise input_error(path, what, error) from None
    except OSError as error:
        if error.filename is None and path is not None and error.errno is not None:
            raise type(error)(error.errno, error.strerror, os.fspath(Path(path))) from error
        raise
    except READ_FAILURES as error:
        raise input_error(path, what, error) from None


def read_csv_rows(
    path: str | os.PathLike, what: str, required: Sequence[str] = ()
) -> tuple[list[str], list[tuple[int, dict[str, str]]]]:
    """A small CSV file read strictly: its header, and each data row with the line it starts on.

    Every row has exactly the header's fields (a row with more or fewer is refused, naming its line, where
    pandas would shift the columns or pad them); blank lines are skipped and counted; an empty file, a
    missing `required` column or undecodable bytes are refused in one line naming the file.

    Parameters
    ----------
    path
        The CSV file.
    what
        What it is, for the messages ("best-known CSV").
    required
        Columns the header must have.

    Returns
    -------
    header, rows
        The column names, and (line, {column: text}) per data row.
    """
    path = Path(path)
    with reading(path, what):
        text = path.read_text(encoding="utf-8")
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    rows: list[tuple[int, dict[str, str]]] = []
    previous = 0
    try:
        for record in reader:
            line, previous = previous + 1, reader.line_num
            if not record:
                continue
            if header is None:
                header = [name.strip() for name in record]
                continue
            if len(record) != len(header):
                raise InputError(
                    f"{path}: line {line}: {len(record)} fields where the header has {len(header)} ({','.join(header)})"
                )
            rows.append((line, dict(zip(header, record, strict=True))))
    except csv.Error as error:
        raise InputError(f"{path}: line {reader.line_num}: not readable as CSV ({error})") from None
    if header is None:
        raise InputError(f"{path}: empty {what}; expected a header line ({','.join(required) or 'column names'})")
    missing = [name for name in required if name not in header]
    if missing:
        raise InputError(
            f"{path}: {what} needs columns {','.join(required)}; missing {', '.join(missing)} "
            f"(it has {','.join(header)})"
        )
    return header, rows
