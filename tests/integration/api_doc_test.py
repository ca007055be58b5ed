#!/usr/bin/python3
"""docs/dbus-api.md documents every member of systemd/org.rttloc.Locator1.xml, the API's source
of truth, with its exact signature, and documents nothing the XML lacks."""
import os
import re
import sys
import unittest
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402


def expected_lines(interface):
    """The documentation lines the XML asks for, e.g. 'a{sv} GetPosterior(u max_cells)'."""
    lines = []
    for member in interface:
        name = member.get("name")
        if member.tag == "method":
            ins = [f"{a.get('type')} {a.get('name')}" for a in member.findall("arg")
                   if a.get("direction", "in") == "in"]
            outs = [a.get("type") for a in member.findall("arg") if a.get("direction") == "out"]
            lines.append(f"{''.join(outs) or 'void'} {name}({', '.join(ins)})")
        elif member.tag == "signal":
            args = [f"{a.get('type')} {a.get('name')}" for a in member.findall("arg")]
            lines.append(f"{name}({', '.join(args)})")
        elif member.tag == "property":
            const = any(a.get("value") == "const" for a in member.findall("annotation"))
            flags = "readonly, const" if const else ("readonly" if member.get("access") == "read"
                                                     else "readwrite")
            lines.append(f"{member.get('type')} {name} [{flags}]")
    return lines


class ApiDocTest(unittest.TestCase):
    def test_every_member_is_documented_with_its_signature(self):
        root = ET.fromstring(harness.read_text(
            os.path.join(harness.SOURCE_DIR, "systemd", "org.rttloc.Locator1.xml")))
        doc = harness.read_text(os.path.join(harness.SOURCE_DIR, "docs", "dbus-api.md"))
        blocks = re.findall(r"```text\n(.*?)```", doc, re.S)
        by_interface = {}
        for block in blocks:
            match = re.search(r"^Interface\s+(\S+)$", block, re.M)
            if match:
                by_interface[match.group(1)] = block
        interfaces = root.findall("interface")
        self.assertEqual(sorted(by_interface), sorted(i.get("name") for i in interfaces))
        for interface in interfaces:
            block = by_interface[interface.get("name")]
            documented = [line.strip() for line in block.splitlines()]
            for line in expected_lines(interface):
                found = any(d == line or re.match(r"^(Methods|Signals|Properties)\s+" +
                                                  re.escape(line) + "$", d) for d in documented)
                self.assertTrue(found, f"{interface.get('name')}: '{line}' is not documented")
            # ... and nothing more: every member-looking line is in the XML.
            names = {m.get("name") for m in interface}
            for d in documented:
                d = re.sub(r"^(Methods|Signals|Properties)\s+", "", d)
                member = re.match(r"^(?:\S+ )?([A-Z][A-Za-z]+)(?:\(| \[)", d)
                if member and (d.endswith("]") or d.endswith(")")):
                    self.assertIn(member.group(1), names, f"'{d}' is not in the XML")


if __name__ == "__main__":
    unittest.main()
