"""Which ROS_DOMAIN_ID a trial runs in: one trial per domain on this machine.

Two trials in one domain hear each other's topics, and both fail. A runner claims its
domain for as long as it runs by holding an exclusive lock on a file named after
it (``flock``: the lock goes with the process, however it ends), so a domain drawn
at random skips those of trials already running here, and one given explicitly that
a running trial holds is refused. Trials started by other programs are not seen.

This module imports neither rclpy nor message types.
"""

import fcntl
import os
import random
import tempfile
from pathlib import Path

#: The domains ROS 2 allows with the default port mapping (Fast DDS: 0-232).
LOWEST, HIGHEST = 0, 232
#: The domains drawn from when none is given: clear of 0, the default everyone shares.
DRAWN = range(1, 101)


class DomainError(ValueError):
    """A domain that cannot be used; the message is one line."""


def check_domain(value):
    """``value`` as a domain id, or :class:`DomainError` outside 0-232."""
    try:
        domain = int(value)
    except (TypeError, ValueError):
        raise DomainError(f'ROS_DOMAIN_ID must be an integer, got {value!r}') from None
    if not LOWEST <= domain <= HIGHEST:
        raise DomainError(f'ROS_DOMAIN_ID {domain} is outside {LOWEST}-{HIGHEST}')
    return domain


class DomainClaim:
    """A domain held for one trial: :attr:`domain_id`; :meth:`release` (or the end of
    the process) gives it back."""

    def __init__(self, domain_id, handle):
        self.domain_id = domain_id
        self._handle = handle

    def release(self):
        """Give the domain back."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None


def claim_domain(domain_id=None, lock_dir=None, rng=None):
    """Claim ``domain_id``, or a free one drawn from :data:`DRAWN` when it is None.

    Raises
    ------
    DomainError
        If ``domain_id`` is outside 0-232 or held by a trial running on this
        machine, or (drawing) every domain of :data:`DRAWN` is held.
    """
    lock_dir = Path(lock_dir or default_lock_dir())
    lock_dir.mkdir(parents=True, exist_ok=True)
    if domain_id is not None:
        domain_id = check_domain(domain_id)
        handle = _try_lock(lock_dir, domain_id)
        if handle is None:
            raise DomainError(f'ROS_DOMAIN_ID {domain_id} is in use by a trial running on this '
                              f'machine ({_holder(lock_dir, domain_id)}); give another, or '
                              'none to draw a free one')
        return DomainClaim(domain_id, handle)
    candidates = list(DRAWN)
    (rng or random.Random()).shuffle(candidates)
    for candidate in candidates:
        handle = _try_lock(lock_dir, candidate)
        if handle is not None:
            return DomainClaim(candidate, handle)
    raise DomainError(f'every ROS_DOMAIN_ID of {DRAWN.start}-{DRAWN.stop - 1} is in use by a '
                      'trial running on this machine')


def default_lock_dir():
    """Where the lock files live: one directory per user in the system's temp dir."""
    return Path(tempfile.gettempdir()) / f'formation_trials-{os.getuid()}' / 'domains'


def _try_lock(lock_dir, domain_id):
    handle = open(lock_dir / f'{domain_id}.lock', 'a+', encoding='ascii')
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    handle.seek(0)
    handle.truncate()
    handle.write(f'{os.getpid()}\n')
    handle.flush()
    return handle


def _holder(lock_dir, domain_id):
    try:
        pid = (lock_dir / f'{domain_id}.lock').read_text(encoding='ascii').strip()
    except OSError:
        pid = ''
    return f'pid {pid}' if pid else 'pid unknown'
