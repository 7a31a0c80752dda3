"""What a run leaves behind: temporary files of writes that a killed process never finished, found by the
pid in their name (`NAME.tmp-PID`, `.NAME.tmp-PID`), and whether that process is still alive."""
import os
import re

TEMPORARY = re.compile(r"\.tmp-(\d+)(\.[A-Za-z0-9]+)?$")


def process_alive(pid):
    """Whether process `pid` runs on this host (a process of another user counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(directory):
    """Remove the temporary files in `directory` whose writing process is gone; returns their names."""
    removed = []
    try:
        names = os.listdir(directory)
    except OSError:
        return removed
    for name in names:
        match = TEMPORARY.search(name)
        path = os.path.join(directory, name)
        if match and int(match.group(1)) != os.getpid() and not process_alive(int(match.group(1))) \
                and os.path.isfile(path) and not os.path.islink(path):
            try:
                os.remove(path)
                removed.append(name)
            except OSError:
                pass
    return removed
