"""Process memory probes shared by the benchmarks (Linux ``/proc``; None elsewhere)."""


def status_kb(key):
    """A ``/proc/self/status`` field in kB (``VmRSS``, ``VmHWM`` ...), or None."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def reset_peak():
    """Reset the resident high-water mark ``VmHWM`` (writes 5 to clear_refs); False if not
    permitted."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False
