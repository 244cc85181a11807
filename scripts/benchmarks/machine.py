"""The machine line of the benchmark reports: processor, cores, Python and package versions."""

from __future__ import annotations


def machine_line(**versions: str) -> str:
    """One line naming the processor, the core count, Python and the given package versions."""
    import os
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            names = [line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")]
        if names:
            cpu = names[0]
    except OSError:
        pass
    extra = "".join(f", {name} {version}" for name, version in versions.items())
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}{extra}"
