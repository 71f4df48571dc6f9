"""xacro files, expanded by the ``xacro`` package (ROS's macro language for URDF) before reading.

The expanded document is read like any URDF: native pm2e elements, Drake's ball constraints or a
plain tree with a sidecar. A missing ``xacro`` package, a failed include or any other xacro error
is one line naming the file.

The expansion is bounded, by counts that do not depend on the machine's speed: at most
:data:`MAX_EXPANSIONS` elements evaluated (macro bodies, blocks and included files counted each
time they are expanded), no evaluated text (a property, an attribute, an expression's value)
longer than :data:`MAX_TEXT`, and the expanded document at most
:data:`~pm2e_pin.model.urdf.MAX_XML_BYTES`. A macro that calls itself twice per level (2^n
elements) or a property that doubles itself stops there with one line, instead of running for
hours or filling the memory. The line numbers of the expanded document are not the file's: the
messages about it name elements without them.
"""
from __future__ import annotations

import contextlib
import io
import threading

from lxml import etree

from ..errors import ModelError
from ..model.urdf import MAX_XML_BYTES

#: elements xacro may evaluate in one expansion (the largest robots of example-robot-data: about 4,000)
MAX_EXPANSIONS = 20_000
#: characters of one evaluated text (a mesh path, an attribute, a property's value)
MAX_TEXT = 1 << 20

_XACRO_LOCK = threading.Lock()  # the bounds are set on xacro's module functions, one expansion at a time


class ExpansionBound(BaseException):
    """An expansion went past one of the bounds (its message says which). Not an ``Exception``:
    xacro wraps those of an expression in its own, with the expression's whole nesting."""


@contextlib.contextmanager
def bounded(xacro):
    """Count xacro's element evaluations and measure its evaluated texts for the duration
    (xacro calls its module-level ``eval_all`` and ``eval_text`` by name, recursively)."""
    eval_all, eval_text = xacro.eval_all, xacro.eval_text
    count = [0]

    def counted_eval_all(node, macros, symbols):
        count[0] += 1
        if count[0] > MAX_EXPANSIONS:
            raise ExpansionBound(f"the expansion evaluates more than {MAX_EXPANSIONS:,} elements (a macro that "
                                 "calls itself or a macro called in a loop of doublings?): pm2e stops there")
        return eval_all(node, macros, symbols)

    def measured_eval_text(text, symbols):
        value = eval_text(text, symbols)
        if isinstance(value, (str, bytes, list, tuple, dict)) and len(value) > MAX_TEXT:
            raise ExpansionBound(f"an evaluated text is longer than {MAX_TEXT:,} characters (a property that "
                                 f"doubles itself?), in '{' '.join(str(text).split())[:60]}': pm2e stops there")
        return value

    with _XACRO_LOCK:
        xacro.eval_all, xacro.eval_text = counted_eval_all, measured_eval_text
        try:
            yield
        finally:
            xacro.eval_all, xacro.eval_text = eval_all, eval_text


def expand(path: str) -> etree._Element:
    """The URDF root element of the expanded xacro file (its elements without line numbers)."""
    try:
        import xacro
    except ImportError:
        raise ModelError(path, None, "reading a xacro file needs the xacro package: pip install xacro "
                         "(or pip install 'pm2e-pin[test]')") from None
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), bounded(xacro):
            doc = xacro.process_file(path)
    except ExpansionBound as exc:
        raise ModelError(path, "xacro", str(exc)) from None
    except RecursionError:
        raise ModelError(path, "xacro", "the expansion nests too deeply (a macro that calls itself?)") from None
    except Exception as exc:  # noqa: BLE001 - xacro raises XacroException, OSError, ... with a message each
        text = " ".join(str(exc).split()) or type(exc).__name__
        if "include" in text.lower() or isinstance(exc, OSError):
            text = f"unresolved include: {text}"
        raise ModelError(path, "xacro", text) from None
    except SystemExit:  # xacro exits on some errors after printing them
        raise ModelError(path, "xacro", " ".join(stderr.getvalue().split()) or "xacro failed") from None
    xml = doc.toxml().encode()
    if len(xml) > MAX_XML_BYTES:
        raise ModelError(path, "xacro", f"the expanded document is larger than {MAX_XML_BYTES >> 20} MiB: pm2e "
                         "stops there")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)
    root = etree.fromstring(xml, parser)
    for el in root.iter():
        el.sourceline = 0  # no line (None): the expanded document's lines are not the file's
    return root
