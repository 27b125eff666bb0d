"""``visgail.kernels``: importing visgail pins torch's CPU kernels to AVX2 on x86-64."""

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from visgail import kernels
from visgail.studies import sweep

X86_AVX2 = platform.machine().lower() in kernels.X86_64 and " avx2" in Path("/proc/cpuinfo").read_text()
needs_avx2 = pytest.mark.skipif(not X86_AVX2, reason="an x86-64 processor with AVX2")
PROBE = (
    "import torch, warnings; warnings.simplefilter('error'); {before}import visgail; "
    "print(torch.backends.cpu.get_cpu_capability())"
)
BEST = "import torch; print(torch.backends.cpu.get_cpu_capability())"  # without visgail: the processor's best


def _python(code: str, **env: str | None) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k not in kernels.PINS}
    environ |= {k: v for k, v in env.items() if v is not None}
    return subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, timeout=120)


def _capability(before: str = "", **env: str | None) -> str:
    done = _python(PROBE.format(before=before), **env)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


@needs_avx2
def test_importing_visgail_runs_torchs_avx2_kernels_and_says_so():
    assert _capability() == "AVX2"  # torch imported first: no operator had run yet
    done = _python("import os, visgail; print(os.environ['ATEN_CPU_CAPABILITY'], os.environ['ONEDNN_MAX_CPU_ISA'])")
    assert done.stdout.split() == ["avx2", "AVX2"]


@needs_avx2
def test_a_choice_in_the_environment_is_kept():
    assert _capability(ATEN_CPU_CAPABILITY="default") == "DEFAULT"  # ATen's unvectorised kernels, as asked
    done = _python("import os, visgail; print(os.environ['ONEDNN_MAX_CPU_ISA'])", ONEDNN_MAX_CPU_ISA="ALL")
    assert done.stdout.strip() == "ALL"


@needs_avx2
def test_an_operator_run_before_the_import_is_warned_of_where_it_fixed_other_kernels():
    best = _python(BEST).stdout.strip()
    done = _python(PROBE.format(before="torch.ones(3).softmax(0); "))
    if best == "AVX2":  # the operator ran on AVX2 kernels anyway: nothing to warn of
        assert done.returncode == 0 and done.stdout.strip() == "AVX2"
    else:
        assert done.returncode != 0 and "RuntimeWarning: torch runs its AVX512 CPU kernels" in done.stderr


def test_the_sweep_cache_keys_the_kernels_asked_for(monkeypatch):
    job = {"seed": 0}
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")
    monkeypatch.setenv("ONEDNN_MAX_CPU_ISA", "AVX2")
    pinned = sweep.job_key(kernels.requested_kernels, job)
    assert kernels.requested_kernels() == "ATEN_CPU_CAPABILITY=avx2,ONEDNN_MAX_CPU_ISA=AVX2"
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx512")
    assert sweep.job_key(kernels.requested_kernels, job) != pinned
    for name in kernels.PINS:
        monkeypatch.delenv(name)
    assert kernels.requested_kernels() == "unset"
