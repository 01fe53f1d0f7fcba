;;; psl-rules.el --- PSL rule files, with `pslc lsp' through eglot  -*- lexical-binding: t -*-

;; A major mode for PSL rule files (`*.psl'): comments (`//', `#', `/* */'),
;; quoted constants, and eglot starting `pslc lsp' for them.  Eglot is built into
;; Emacs 29 and later; for Emacs 26.3 to 28 install it from ELPA (Debian 12:
;; `apt-get install elpa-eglot').  Load this file from your init file, e.g.
;; (load "/path/to/pslc/editors/emacs/psl-rules.el").

(defvar psl-mode-syntax-table
  (let ((st (make-syntax-table)))
    (modify-syntax-entry ?/ ". 124b" st)
    (modify-syntax-entry ?* ". 23" st)
    (modify-syntax-entry ?# "< b" st)
    (modify-syntax-entry ?\n "> b" st)
    (modify-syntax-entry ?' "\"" st)
    (modify-syntax-entry ?_ "_" st)
    st)
  "Syntax table of `psl-mode'.")

(define-derived-mode psl-mode prog-mode "PSL"
  "Major mode for PSL rule files."
  (setq-local comment-start "// ")
  (setq-local comment-start-skip "\\(//+\\|#+\\)\\s-*"))

(add-to-list 'auto-mode-alist '("\\.psl\\'" . psl-mode))

(with-eval-after-load 'eglot
  (add-to-list 'eglot-server-programs '(psl-mode . ("pslc" "lsp"))))

(add-hook 'psl-mode-hook #'eglot-ensure)

(provide 'psl-rules)
;;; psl-rules.el ends here
