"""The command-line programs of the trial tooling (thin: arguments in, a library call,
a status out)."""
