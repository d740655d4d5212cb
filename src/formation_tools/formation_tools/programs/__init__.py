"""The command-line programs of the ros2 stand-ins (thin: arguments in, a library call,
a status out)."""
