"""augment.dataset"""
