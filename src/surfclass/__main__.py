"""`python -m surfclass` runs the command line."""

from surfclass.cli import main

main()
