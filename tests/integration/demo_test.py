#!/usr/bin/python3
"""daemon/demo (the README's first command), shortened: it shows watch lines with the error
against the simulator's truth, writes the heat map and says where, and leaves nothing running."""
import os
import re
import sys
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402


def processes_mentioning(text):
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if text.encode() in f.read():
                    found.append(int(pid))
        except OSError:
            pass
    return found


class DemoTest(unittest.TestCase):
    def test_demo_shows_fixes_writes_the_map_and_cleans_up(self):
        env = dict(os.environ, RTTLOC_DEMO_SECONDS="8", RTTLOC_BUILD_DIR=harness.BUILD_DIR,
                   RTTLOC_DEMO_NO_INSTALL="1")
        result = harness.run([os.path.join(harness.SOURCE_DIR, "daemon", "demo")], env=env,
                             timeout=600)
        self.assertEqual(result.returncode, 0, result.stdout + result.stderr)
        out = result.stdout
        lines = re.findall(r"^\d\d:\d\d:\d\d\.\d{3} x=\S+ y=\S+ level=\d+ accuracy=\S+ aps=\d+ "
                           r"error=(\d+\.\d\d)$", out, re.M)
        self.assertGreaterEqual(len(lines), 5, out)
        summary = re.search(r"(\d+) fixes, median error against the simulator's truth ([0-9.]+) m",
                            out)
        self.assertIsNotNone(summary, out)
        self.assertEqual(int(summary.group(1)), len(lines))
        svg = re.search(r"heat map: (\S+\.svg)", out).group(1)
        self.assertTrue(os.path.isfile(svg))
        self.assertIn("</svg>", harness.read_text(svg))
        work = re.search(r"private bus \(unix:path=(\S+)/bus\)", out).group(1)
        self.assertFalse(os.path.exists(work), "the demo left its folder behind")
        self.assertEqual(processes_mentioning(work), [], "the demo left processes running")


if __name__ == "__main__":
    unittest.main()
