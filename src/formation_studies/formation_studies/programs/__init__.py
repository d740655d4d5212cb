"""The command-line program of studies (thin: arguments in, a library call, a status out)."""
