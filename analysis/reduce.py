"""Reduce eq. 15 and our H-infinity controller to sixth order (stochastic balanced truncation)
and compare with the printed eq. 16.  Usage: python analysis/reduce.py"""

import argparse

from biped_zmp.report.reduction_report import format_comparison, reduction_comparison

if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__).parse_args()
    print(format_comparison(reduction_comparison()))
