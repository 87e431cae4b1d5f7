"""
The command line
================

``vmc solve`` solves a dissertation scenario or a problem file and prints a
summary; its exit status is 0 for a success, 3 for ``ViolatedBetweenNodes``
and 1 for any other status. Here it runs in-process through
:func:`vmc.cli.main`, with the same arguments as on a shell::

    vmc solve robot --case 1 --method bvmc --nodes 25
"""

from vmc.cli import main

code = main(["solve", "robot", "--case", "1", "--method", "bvmc", "--nodes", "25"])
print("exit status", code)

# %%
# Breakwell's problem with the analytic bound ``l``, solved by VMC:
code = main(["solve", "breakwell", "--l", "0.1111111111", "--method", "vmc", "--nodes", "25"])
print("exit status", code)
