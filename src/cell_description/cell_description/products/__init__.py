"""Products: a product is a folder with a documented ``product.yaml`` and one mesh per stage.

Use :func:`load_product` with a built-in name (:func:`builtin_products`) or a folder path. The
format is in the package README, section "Product folders"; bad input raises
:class:`cell_description.errors.ProductError` naming the file, the field and the value.
"""
from .loader import (BUILTIN_DIR, PRODUCT_FILES, ModelTable, Operation, Product, Stage, builtin_products,
                     load_product, resolve_product_file)

__all__ = ["BUILTIN_DIR", "PRODUCT_FILES", "ModelTable", "Operation", "Product", "Stage", "builtin_products",
           "load_product", "resolve_product_file"]
