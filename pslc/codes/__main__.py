from pslc.codes import markdown

print(markdown(), end="")
