"""augment.render"""
