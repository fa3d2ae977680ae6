"""The code fingerprints in cache keys: the computing packages', and a named package's for results that run other code."""

from __future__ import annotations

from handeval.study.hashing import COMPUTING_PACKAGES, code_fingerprint, package_fingerprint


def test_the_code_fingerprint_is_that_of_the_computing_packages():
    assert code_fingerprint() == package_fingerprint(COMPUTING_PACKAGES)


def test_method_1s_package_has_a_fingerprint_of_its_own():
    assert "methods" not in COMPUTING_PACKAGES  # so a stored direct test must name it (optimize.confirm)
    methods = package_fingerprint(("methods",))
    assert len(methods) == 64 and methods not in (code_fingerprint(), package_fingerprint(("field",)))
