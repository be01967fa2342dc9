"""Atomic file output: a reader sees a complete file or the old one, never a part."""

import json
import os
from pathlib import Path
import tempfile

__all__ = ['unwritable_reason', 'write_files_atomically', 'write_json_atomically']


def unwritable_reason(path):
    """Return why a file cannot be written at ``path``, in one line, before any work; else None."""
    path = Path(path)
    if path.is_dir():
        return f'{path} is a directory'
    folder = path.parent
    if not folder.is_dir():
        return f'{folder} is not a directory'
    if not os.access(folder, os.W_OK):
        return f'{folder} is not writable'
    return None


def write_files_atomically(contents):
    """
    Write several text files so that each is either complete or untouched.

    Each goes to a synced temporary file in its own folder, renamed into place only
    once all are written.

    Parameters
    ----------
    contents : mapping
        Text to write, by path.

    Raises
    ------
    OSError
        If a file cannot be written; nothing was replaced.

    """
    pending = []
    try:
        for path, text in contents.items():
            path = Path(path)
            handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f'.{path.name}.',
                                                 suffix='.tmp')
            pending.append((temporary, path))
            # mkstemp makes the file private; give it an ordinary file's mode.
            os.fchmod(handle, 0o644)
            with os.fdopen(handle, 'w', encoding='utf-8') as stream:
                stream.write(text)
                stream.flush()
                os.fsync(stream.fileno())
    except BaseException:
        for temporary, _ in pending:
            os.unlink(temporary)
        raise
    for temporary, path in pending:
        os.replace(temporary, path)


def write_json_atomically(path, document):
    """Write the JSON ``document`` atomically to ``path``, creating its folder if needed."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_files_atomically({path: json.dumps(document, indent=2) + '\n'})
