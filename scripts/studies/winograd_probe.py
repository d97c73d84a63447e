# Winograd F(2x2, 3x3) against the direct convolution: the probe behind docs/speed.md (not kept).
# Columns: in, out channels, height, width; ms of the direct conv and of Winograd; relative error;
# ms of its stages (input transform, reshape, batched products, output transform).
import torch, time, torch.nn.functional as F
torch.set_num_threads(2)
def tm(f,reps=7):
    f(); ts=[]
    for _ in range(reps):
        t=time.perf_counter(); f(); ts.append(time.perf_counter()-t)
    ts.sort(); return ts[len(ts)//2]*1000
G=torch.tensor([[1,0,0],[.5,.5,.5],[.5,-.5,.5],[0,0,1]])
BT=torch.tensor([[1,0,-1,0],[0,1,1,0],[0,-1,1,0],[0,1,0,-1]],dtype=torch.float32)
AT=torch.tensor([[1,1,1,0],[0,1,-1,-1]],dtype=torch.float32)
# input transform kernels: V[i,l] = sum_jk BT[i,j] d[j,k] BT[l,k]
KIN=torch.einsum('ij,lk->iljk',BT,BT).reshape(16,1,4,4)
A2=torch.einsum('ij,kl->ikjl',AT,AT).reshape(4,16)  # out (i,k) from M (j,l)
def prep(w):
    U=torch.einsum('ij,ocjk,lk->ilco',G,w,G)
    return U.reshape(16,w.shape[1],w.shape[0]).contiguous()
def wino(x,U,b):
    N,C,h,w=x.shape
    th,tw=(h+1)//2,(w+1)//2
    xp=F.pad(x,(1,2*tw-w+1,1,2*th-h+1))
    V=F.conv2d(xp,KIN.repeat(C,1,1,1),None,2,0,1,C)  # N, C*16, th, tw
    V=V.view(N,C,16,th*tw).permute(2,0,3,1).reshape(16,N*th*tw,C)
    M=torch.bmm(V,U)   # 16,P,K
    K=M.shape[2]
    Y=torch.mm(A2,M.view(16,-1)).view(2,2,N,th,tw,K).permute(2,5,3,0,4,1).reshape(N,K,2*th,2*tw)
    return Y[:,:,:h,:w]+b.view(1,-1,1,1)
def stages(x,U,b):
    N,C,h,w=x.shape; th,tw=(h+1)//2,(w+1)//2
    xp=F.pad(x,(1,2*tw-w+1,1,2*th-h+1)); k=KIN.repeat(C,1,1,1)
    t1=tm(lambda: F.conv2d(xp,k,None,2,0,1,C))
    V=F.conv2d(xp,k,None,2,0,1,C)
    t2=tm(lambda: V.view(N,C,16,th*tw).permute(2,0,3,1).reshape(16,N*th*tw,C))
    V=V.view(N,C,16,th*tw).permute(2,0,3,1).reshape(16,N*th*tw,C)
    t3=tm(lambda: torch.bmm(V,U)); M=torch.bmm(V,U); K=M.shape[2]
    t4=tm(lambda: torch.mm(A2,M.view(16,-1)).view(2,2,N,th,tw,K).permute(2,5,3,0,4,1).reshape(N,K,2*th,2*tw))
    return [round(t,1) for t in (t1,t2,t3,t4)]
for cin,cout,h,w in [(256,256,60,80),(256,128,120,160),(256,256,120,160),(128,128,120,160),(128,128,240,320),(128,64,240,320),(64,64,240,320)]:
    x=torch.randn(1,cin,h,w); wt=torch.randn(cout,cin,3,3)*0.05; b=torch.randn(cout)
    xm=x.to_mkldnn(); wm=torch._C._nn.mkldnn_reorder_conv2d_weight(wt.to_mkldnn(),[1,1],[1,1],[1,1],1)
    d=tm(lambda: torch.mkldnn_convolution(xm,wm,b,[1,1],[1,1],[1,1],1))
    U=prep(wt); y0=F.conv2d(x,wt,b,1,1); y1=wino(x,U,b)
    err=((y0-y1).abs().max()/y0.abs().max()).item()
    print(cin,cout,h,w,'direct %.1f'%d,'wino %.1f'%tm(lambda: wino(x,U,b)),'relerr %.1e'%err,'stages',stages(x,U,b),flush=True)
