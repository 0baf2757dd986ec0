# SPDX-License-Identifier: GPL-3.0-or-later
"""What Blender's shader compiler prints. Blender raises only "Shader Compile
Error, see console" from gpu.shader.create_from_info; the driver's log goes
to the process's standard output or error (CLOG). To show a user's own
errors where they work, the add-on reads that log by pointing both file
descriptors at a temporary file for the one compile."""
from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from typing import Iterator


class Captured:
    """The text written to stdout and stderr inside :func:`captured_output`."""

    text = ""


@contextlib.contextmanager
def captured_output() -> Iterator[Captured]:
    out = Captured()
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    saved = []
    with tempfile.TemporaryFile() as sink:
        try:
            for fd in (1, 2):
                saved.append((fd, os.dup(fd)))
                os.dup2(sink.fileno(), fd)
        except OSError:  # no such descriptor (an embedded Python): nothing to read
            pass
        try:
            yield out
        finally:
            for fd, copy in reversed(saved):
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            out.text = sink.read().decode("utf-8", errors="replace")
