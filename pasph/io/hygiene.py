"""Files as pasph meets them: temporary files of writes that a killed process never finished, found by the
pid in their name (`NAME.tmp-PID`, `.NAME.tmp-PID`), whether that process is still alive, and whether a
path to read is a regular file (a FIFO or a device would block or feed the reader for ever)."""
import os
import re
import stat

TEMPORARY = re.compile(r"\.tmp-(\d+)(\.[A-Za-z0-9]+)?$")


def process_alive(pid):
    """Whether process `pid` runs on this host (a process of another user counts as alive)."""
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):      # no such process, or no such pid at all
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


def not_a_regular_file(path):
    """Why `path` is not a regular file to read (a directory, a FIFO that would block the reader for ever, a
    device, a socket, or nothing at all), or None when it is one (a symbolic link to one included)."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "no such file"
    except OSError as exc:
        return exc.strerror or str(exc)
    if stat.S_ISREG(mode):
        return None
    for test, what in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return f"is {what}, not a regular file"
    return "is not a regular file"
