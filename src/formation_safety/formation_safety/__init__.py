"""The safety path of a trial, independent of the control law: the collision monitor
and the e-stop."""
