#!/usr/bin/python3
"""The manual pages in docs/man/ render without a groff warning, carry the programs' version, and
document every option and command the programs' --help lists and every key rttlocd knows;
rttlocd.conf.5 is what docs/man/conf-to-man writes from etc/rttlocd.conf."""
import os
import re
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

MAN = os.path.join(harness.SOURCE_DIR, "docs", "man")
PAGES = ["rttlocd.8", "rttlocctl.1", "rttloc.1", "rttlocd.conf.5"]


def page(name):
    with open(os.path.join(MAN, name), encoding="utf-8") as f:
        return f.read()


def help_text(*command):
    result = harness.run(list(command) + ["--help"])
    if result.returncode != 0:
        raise AssertionError(f"{command} --help failed: {result.stderr}")
    return result.stdout


def long_options(text):
    """The --options a CLI11 help text lists, --help left out."""
    return sorted(set(re.findall(r"^\s+(?:-\w,)?(--[a-z0-9][a-z0-9-]*)", text, re.M)) - {"--help"})


def subcommands(text):
    if "\nSubcommands:\n" not in text:
        return []
    return re.findall(r"^  ([a-z0-9][a-z0-9-]*) ", text.split("\nSubcommands:\n", 1)[1], re.M)


def roff(word):
    return word.replace("-", "\\-")


class ManTest(unittest.TestCase):
    def assert_documents(self, name, command):
        """Every option and subcommand (recursively) of command's --help is in the page."""
        text = page(name)
        listed = help_text(*command)
        for option in long_options(listed):
            if roff(option) not in text:
                self.fail(f"{name} lacks {' '.join(command)} {option}")
        for sub in subcommands(listed):
            self.assertRegex(text, r'(?m)^\.(?:SS|B|BR|BI)\s+"?' + re.escape(roff(sub)) + r"\b",
                             f"{name} lacks the command {sub}")
            self.assert_documents(name, command + [sub])

    def test_every_option_and_command_is_documented(self):
        self.assert_documents("rttlocd.8", [harness.RTTLOCD])
        self.assert_documents("rttlocctl.1", [harness.RTTLOCCTL])
        self.assert_documents("rttloc.1", [harness.RTTLOC])

    def test_the_help_parsers_find_options_and_commands(self):
        self.assertEqual(long_options("  -h,--help  x\n  --points-needed FLOAT  y\n"),
                         ["--points-needed"])
        self.assertEqual(subcommands("x\nSubcommands:\n  rtt-walks   The ...\n"), ["rtt-walks"])

    def test_every_key_rttlocd_knows_is_documented(self):
        effective = harness.run([harness.RTTLOCD, "--config", "/dev/null", "--print-config"])
        self.assertEqual(effective.returncode, 0, effective.stderr)
        keys = re.findall(r"^\[(\w+)\] (\w+)=", effective.stdout, re.M)
        self.assertGreater(len(keys), 50)
        text = page("rttlocd.conf.5")
        sections = set()
        for section, key in keys:
            sections.add(section)
            if f"\\fB{key}=\\fR" not in text:
                self.fail(f"rttlocd.conf.5 lacks [{section}] {key}")
        for section in sections:
            self.assertIn(f'.SS "[{section}]"', text)

    def test_the_conf_page_is_what_its_generator_writes(self):
        result = harness.run([sys.executable, os.path.join(MAN, "conf-to-man")])
        self.assertEqual(result.returncode, 0, result.stderr)
        if result.stdout != page("rttlocd.conf.5"):
            self.fail("docs/man/rttlocd.conf.5 is stale: run docs/man/conf-to-man > "
                      "docs/man/rttlocd.conf.5")

    def test_pages_render_without_warnings_and_carry_the_version(self):
        version = harness.run([harness.RTTLOCD, "--version"]).stdout.split()[-1]
        for name in PAGES:
            result = subprocess.run(["groff", "-man", "-ww", "-z", "-Tutf8",
                                     os.path.join(MAN, name)],
                                    capture_output=True, text=True, timeout=60)
            self.assertEqual((result.returncode, result.stderr), (0, ""), name)
            title = re.search(r'^\.TH (\S+) (\d) "[0-9-]+" "rttloc ([0-9.]+)"', page(name), re.M)
            self.assertIsNotNone(title, name)
            self.assertEqual(title.group(3), version, name)
            self.assertEqual(title.group(2), name.rsplit(".", 1)[1], name)


if __name__ == "__main__":
    unittest.main()
