"""easyq: learn what a person wants by asking them easy questions.

An implementation of Biyik et al., "Asking Easy Questions: A User-Friendly Approach to
Active Reward Learning" (CoRL 2019). The root package imports nothing heavy on purpose,
so `easyq --help` and the headless commands start fast.
"""

__version__ = "0.1.0"
