"""curvhist"""
