"""The compiled firmware harness and host-built sketches, shared by the firmware tests (skipped
without a C compiler)."""

import pytest

from tests.firmware import host_build


@pytest.fixture(scope="session")
def harness(tmp_path_factory) -> host_build.Harness:
    cc = host_build.compiler()
    if cc is None:
        pytest.skip("no C compiler (gcc/cc, or $CC) on this machine: the firmware C is not tested")
    return host_build.Harness(host_build.build_harness(cc, tmp_path_factory.mktemp("firmware")))


@pytest.fixture(scope="session")
def build(tmp_path_factory):
    """``build(sketch_dir)``: the sketch compiled for the host (once per session)."""
    cc, cxx = host_build.compiler(), host_build.cxx_compiler()
    if cc is None or cxx is None:
        pytest.skip("no C and C++ compiler (gcc/g++, or $CC/$CXX): the sketches are not run")
    workdir = tmp_path_factory.mktemp("sketches")
    built = {}

    def get(sketch_dir):
        if sketch_dir not in built:
            built[sketch_dir] = host_build.build_sketch(cc, cxx, sketch_dir, workdir)
        return built[sketch_dir]

    return get
