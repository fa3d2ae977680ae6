"""A result store shared by this folder's CLI tests: the paper test grid and the example study at the same
coarse grid need the same two finger fields, so they are simulated once per session."""

import pytest


@pytest.fixture(scope="session")
def shared_store(tmp_path_factory):
    return tmp_path_factory.mktemp("store")
