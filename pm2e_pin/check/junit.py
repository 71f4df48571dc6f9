"""JUnit XML for ``pm2e check --junit-xml``: one test case per model x pose x check.

The layout is the one CI services read (Jenkins, GitLab, GitHub Actions reporters, and
pytest's own ``--junit-xml``): ``<testsuites>`` with one ``<testsuite>`` per model file, one
``<testcase classname=MODEL name=POSE::CHECK>`` per :class:`~pm2e_pin.check.Outcome`, and a
``<failure>`` or ``<skipped>`` child where it did not pass.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from .outcome import FAIL, SKIP


def _counts(outcomes) -> dict:
    return {"tests": str(len(outcomes)), "failures": str(sum(o.status == FAIL for o in outcomes)), "errors": "0",
            "skipped": str(sum(o.status == SKIP for o in outcomes)),
            "time": f"{sum(o.seconds for o in outcomes):.6f}"}


def junit_tree(reports) -> ET.ElementTree:
    root = ET.Element("testsuites", {"name": "pm2e check", **_counts([o for r in reports for o in r.outcomes])})
    for r in reports:
        suite = ET.SubElement(root, "testsuite", {"name": r.model, **_counts(r.outcomes)})
        for o in r.outcomes:
            case = ET.SubElement(suite, "testcase", {"classname": r.model, "name": o.name, "time": f"{o.seconds:.6f}"})
            if o.status == FAIL:
                ET.SubElement(case, "failure", {"message": o.line}).text = o.line
            elif o.status == SKIP:
                ET.SubElement(case, "skipped", {"message": o.detail})
            if o.warning:
                ET.SubElement(case, "system-out").text = o.warning
    ET.indent(root)
    return ET.ElementTree(root)


def write_junit_xml(reports, path) -> None:
    junit_tree(reports).write(path, encoding="utf-8", xml_declaration=True)
