"""augment.perf"""
