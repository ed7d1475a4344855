import argparse
import sys

from simnode.sim.node import add_args, main

ap = argparse.ArgumentParser(prog="python -m simnode.sim", description="the sim node")
add_args(ap)
sys.exit(main(ap.parse_args()))
