"""xacro files, expanded by the ``xacro`` package (ROS's macro language for URDF) before reading.

The expanded document is read like any URDF: native pm2e elements, Drake's ball constraints or a
plain tree with a sidecar. A missing ``xacro`` package, a failed include or any other xacro error
is one line naming the file.
"""
from __future__ import annotations

import contextlib
import io

from lxml import etree

from ..errors import ModelError


def expand(path: str) -> etree._Element:
    """The URDF root element of the expanded xacro file."""
    try:
        import xacro
    except ImportError:
        raise ModelError(path, None, "reading a xacro file needs the xacro package: pip install xacro "
                         "(or pip install 'pm2e-pin[test]')") from None
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            doc = xacro.process_file(path)
    except Exception as exc:  # noqa: BLE001 - xacro raises XacroException, OSError, ... with a message each
        text = " ".join(str(exc).split()) or type(exc).__name__
        if "include" in text.lower() or isinstance(exc, OSError):
            text = f"unresolved include: {text}"
        raise ModelError(path, "xacro", text) from None
    except SystemExit:  # xacro exits on some errors after printing them
        raise ModelError(path, "xacro", " ".join(stderr.getvalue().split()) or "xacro failed") from None
    xml = doc.toxml()
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)
    return etree.fromstring(xml.encode(), parser)
