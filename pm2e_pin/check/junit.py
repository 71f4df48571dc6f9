"""JUnit XML for ``pm2e check --junit-xml``: one test case per model x pose x check.

The layout is the one CI services read (Jenkins, GitLab, GitHub Actions reporters, and
pytest's own ``--junit-xml``): ``<testsuites>`` with one ``<testsuite>`` per model file, one
``<testcase classname=MODEL name=POSE::CHECK>`` per :class:`~pm2e_pin.check.Outcome`, and a
``<failure>`` or ``<skipped>`` child where it did not pass.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from ..files import write_atomic
from .outcome import FAIL, SKIP

#: what XML 1.0 does not allow in a document (control characters but tab, newline and carriage
#: return; lone surrogates, e.g. from an undecodable file name; U+FFFE and U+FFFF)
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def xml_text(text: str) -> str:
    """``text`` with every character XML 1.0 forbids written as a visible escape (``\x1b``,
    ``\udc80``), so that a model path, a pose name or an expectation key with control
    characters in it still gives a well-formed report that says what was there."""
    return _NOT_XML.sub(lambda m: f"\\x{ord(m.group()):02x}" if ord(m.group()) < 0x100
                        else f"\\u{ord(m.group()):04x}", str(text))


def _counts(outcomes) -> dict:
    return {"tests": str(len(outcomes)), "failures": str(sum(o.status == FAIL for o in outcomes)), "errors": "0",
            "skipped": str(sum(o.status == SKIP for o in outcomes)),
            "time": f"{sum(o.seconds for o in outcomes):.6f}"}


def _element(parent, tag: str, attributes: dict, text: str | None = None):
    el = ET.SubElement(parent, tag, {k: xml_text(v) for k, v in attributes.items()})
    if text is not None:
        el.text = xml_text(text)
    return el


def junit_tree(reports) -> ET.ElementTree:
    root = ET.Element("testsuites", {"name": "pm2e check", **_counts([o for r in reports for o in r.outcomes])})
    for r in reports:
        suite = _element(root, "testsuite", {"name": r.model, **_counts(r.outcomes)})
        for o in r.outcomes:
            case = _element(suite, "testcase", {"classname": r.model, "name": o.name, "time": f"{o.seconds:.6f}"})
            if o.status == FAIL:
                _element(case, "failure", {"message": o.line}, o.line)
            elif o.status == SKIP:
                _element(case, "skipped", {"message": o.detail})
            if o.warning:
                _element(case, "system-out", {}, o.warning)
    ET.indent(root)
    return ET.ElementTree(root)


def write_junit_xml(reports, path) -> None:
    """Write the report (atomically); a path that cannot be written raises
    :class:`~pm2e_pin.errors.Pm2eError` naming it."""
    root = junit_tree(reports).getroot()
    write_atomic(path, ET.tostring(root, encoding="utf-8", xml_declaration=True), "JUnit XML report")
