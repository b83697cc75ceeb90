class Mount: pass
